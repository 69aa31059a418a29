// A 1 kHz force-control loop around ForceLab's controller, as a ros2_control controller or a
// libfranka torque callback would hold it (docs/deploy.md walks through it). The robot here is
// a stand-in (FakeRobot) so that the example compiles and runs anywhere: replace its two calls
// with your robot's.
//
//   c++ -std=c++17 -O2 loop_1khz.cpp -I ../../include -L <target>/debug -lforcelab_capi
//       -Wl,-rpath,<target>/debug -o loop_1khz
//   ./loop_1khz TUNED.toml [steps]
//
// Where each call goes:
// - fl_controller_new: once, outside the real-time loop (it reads files and allocates): in
//   ros2_control's on_configure(), or before franka::Robot::control().
// - fl_controller_reset_at: when the loop starts (on_activate(), or the first callback), with
//   the measured joint angles, so the first torque is bumpless.
// - fl_controller_step: every period, in update() or the torque callback: it allocates nothing,
//   takes no lock, does no I/O. Give it the measured q (and qd if you have them) and the wrist
//   sensor's wrench ON the tool in the sensor's axes; send the torques it writes.
// - on a status other than FL_STATUS_OK the torques are the safe output (the last good torque
//   held, or zero): send them, and log the status outside the loop.
// - fl_controller_free: in on_cleanup(), after the loop.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <thread>
#include <vector>

#include "forcelab_control.h"

namespace {

// Stands in for the robot: reads joint angles and a wrench, takes torques. This one holds the
// arm where it is and reports no contact force.
struct FakeRobot {
    std::vector<double> q;
    void read(double *q_out, double *wrench_out) const {
        for (size_t i = 0; i < q.size(); i++) q_out[i] = q[i];
        for (int i = 0; i < 6; i++) wrench_out[i] = 0.0;
    }
    void send(const double * /*tau*/) {}
};

struct ControllerDeleter {
    void operator()(FlController *c) const { fl_controller_free(c); }
};

}  // namespace

int main(int argc, char **argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: loop_1khz TUNED.toml [steps]\n");
        return 2;
    }
    const long steps = argc > 2 ? std::atol(argv[2]) : 1000;
    char err[512];
    // Outside the loop: load, allocate.
    std::unique_ptr<FlController, ControllerDeleter> c(
        fl_controller_new(argv[1], nullptr, FL_FAULT_ACTION_HOLD_LAST, 0.0, err, sizeof err));
    if (!c) {
        std::fprintf(stderr, "loop_1khz: %s\n", err);
        return 1;
    }
    const size_t n = fl_controller_dof(c.get());
    const double period_s = fl_controller_period_s(c.get());
    FakeRobot robot{std::vector<double>(n, 0.0)};
    std::vector<double> q(n), tau(n);
    double wrench[6];
    robot.read(q.data(), wrench);
    robot.q = q;
    if (fl_controller_reset_at(c.get(), q.data(), n) != FL_STATUS_OK) return 1;

    // The loop: the controller's period on a steady clock.
    const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(period_s));
    auto next = std::chrono::steady_clock::now();
    const auto start = next;
    long faults = 0;
    for (long k = 0; k < steps; k++) {
        robot.read(q.data(), wrench);
        // The time on the controller's clock: its period times the step count (a real loop may
        // pass its own clock; the controller checks the step against its period).
        const double t = static_cast<double>(k) * period_s;
        const FlStatus s = fl_controller_step(c.get(), t, q.data(), n, nullptr, 0, wrench, 6, tau.data(), n);
        if (s != FL_STATUS_OK) faults++;
        robot.send(tau.data());
        next += period;
        std::this_thread::sleep_until(next);
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("loop_1khz: %ld steps of %.4f s in %.3f s wall, %ld faults, tau[0] = %.4f N m\n", steps, period_s,
                wall, faults, tau[0]);
    return faults == 0 ? 0 : 1;
}
