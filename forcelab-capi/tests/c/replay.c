/* The C API's test program (forcelab-capi/tests/c_program.rs compiles and runs it): builds the
 * controller of a scenario, replays a recorded control loop through it and writes the torques,
 * then checks the API's answers to bad input.
 *
 * usage: replay SCENARIO INPUTS OUTPUT
 *   INPUTS: one line per control step: t q_1 ... q_n f_x f_y f_z (what the robot measured)
 *   OUTPUT: one line per step: tau_1 ... tau_n (%.17g, exact)
 * Exit status 0 when every check passed; a message on stderr names the first that did not. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "forcelab_control.h"

#define MAX_JOINTS 32

static int fail(const char *what) {
    fprintf(stderr, "replay: FAILED: %s\n", what);
    return 1;
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: replay SCENARIO INPUTS OUTPUT\n");
        return 2;
    }
    char err[512];

    /* A scenario that does not exist: NULL and a message naming the file. */
    FlController *none = fl_controller_new("/nonexistent/scenario.toml", NULL, FL_FAULT_ACTION_HOLD_LAST, 0.0, err, sizeof err);
    if (none != NULL) return fail("a missing scenario gave a controller");
    if (strstr(err, "/nonexistent/scenario.toml") == NULL) return fail("the error does not name the file");
    /* A NULL path, and a too-short error buffer (cut, NUL-terminated). */
    char tiny[8];
    if (fl_controller_new(NULL, NULL, FL_FAULT_ACTION_HOLD_LAST, 0.0, tiny, sizeof tiny) != NULL) return fail("NULL path");
    if (strlen(tiny) != sizeof tiny - 1) return fail("the error was not cut to the buffer");

    FlController *c = fl_controller_new(argv[1], NULL, FL_FAULT_ACTION_HOLD_LAST, 0.0, err, sizeof err);
    if (c == NULL) {
        fprintf(stderr, "replay: %s\n", err);
        return fail("the scenario did not load");
    }
    size_t n = fl_controller_dof(c);
    if (n == 0 || n > MAX_JOINTS) return fail("joint count");
    if (!(fl_controller_period_s(c) > 0.0)) return fail("control period");

    FILE *in = fopen(argv[2], "r");
    FILE *out = fopen(argv[3], "w");
    if (in == NULL || out == NULL) return fail("cannot open the input or output file");
    /* Read the whole record first, so that the timed loop is the controller's calls alone. */
    size_t row = n + 4, cap = 1024, rows = 0;
    double *rec = malloc(cap * row * sizeof(double));
    if (rec == NULL) return fail("out of memory");
    for (;;) {
        if (rows == cap) {
            cap *= 2;
            double *more = realloc(rec, cap * row * sizeof(double));
            if (more == NULL) return fail("out of memory");
            rec = more;
        }
        double *r = rec + rows * row;
        if (fscanf(in, "%lf", &r[0]) != 1) break;
        for (size_t i = 1; i < row; i++)
            if (fscanf(in, "%lf", &r[i]) != 1) return fail("short input line");
        rows++;
    }
    fclose(in);
    double *taus = malloc((rows > 0 ? rows : 1) * n * sizeof(double));
    if (taus == NULL) return fail("out of memory");
    double t = 0.0, q[MAX_JOINTS], f[3], tau[MAX_JOINTS];
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (size_t k = 0; k < rows; k++) {
        const double *r = rec + k * row;
        FlStatus s = fl_controller_step(c, r[0], r + 1, n, NULL, 0, r + 1 + n, 3, taus + k * n, n);
        if (s != FL_STATUS_OK) {
            fprintf(stderr, "replay: step %zu: %s\n", k, fl_status_message(s));
            return fail("a recorded step was refused");
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double step_ns = 1e9 * (double)(t1.tv_sec - t0.tv_sec) + (double)(t1.tv_nsec - t0.tv_nsec);
    for (size_t k = 0; k < rows; k++)
        for (size_t i = 0; i < n; i++) fprintf(out, i + 1 < n ? "%.17g " : "%.17g\n", taus[k * n + i]);
    fclose(out);
    long steps = (long)rows;
    if (rows > 0) {
        const double *r = rec + (rows - 1) * row;
        t = r[0];
        memcpy(q, r + 1, n * sizeof(double));
        memcpy(f, r + 1 + n, 3 * sizeof(double));
        memcpy(tau, taus + (rows - 1) * n, n * sizeof(double));
    }
    free(rec);
    free(taus);
    if (steps < 1000) return fail("too few steps replayed");
    if (fl_controller_in_contact(c) != 1) return fail("not in contact at the end of the crack");
    if (!isfinite(fl_controller_integral_n(c)) || fl_controller_integral_n(c) == 0.0) return fail("integral");
    double w[MAX_JOINTS];
    if (fl_controller_w_hat(c, w, n) != FL_STATUS_OK || !isfinite(w[0])) return fail("w_hat");

    /* Bad input: a status, the safe output (the last torque held), no crash. */
    double held[MAX_JOINTS];
    memcpy(held, tau, sizeof tau);
    double nan_q[MAX_JOINTS];
    for (size_t i = 0; i < n; i++) nan_q[i] = NAN;
    if (fl_controller_step(c, t + fl_controller_period_s(c), nan_q, n, NULL, 0, f, 3, tau, n) != FL_STATUS_NOT_FINITE)
        return fail("NaN angles");
    if (memcmp(held, tau, n * sizeof(double)) != 0) return fail("the safe output is not the held torque");
    if (fl_controller_step(c, t, q, n - 1, NULL, 0, f, 3, tau, n) != FL_STATUS_WRONG_LENGTH) return fail("short q");
    if (fl_controller_step(c, t, q, n, NULL, 0, f, 3, tau, n - 1) != FL_STATUS_WRONG_LENGTH) return fail("short tau");
    if (fl_controller_step(c, t, NULL, n, NULL, 0, f, 3, tau, n) != FL_STATUS_NULL_POINTER) return fail("NULL q");
    if (fl_controller_step(NULL, t, q, n, NULL, 0, f, 3, tau, n) != FL_STATUS_NULL_POINTER) return fail("NULL handle");
    if (fl_controller_step(c, t + 10.0, q, n, NULL, 0, f, 3, tau, n) != FL_STATUS_RATE_OFF) return fail("a 10 s gap");
    if (fl_controller_status(c) != FL_STATUS_RATE_OFF) return fail("status");
    if (fl_controller_faults(c) != 3) return fail("fault count (NaN, short q, the gap)");
    if (fl_controller_reset(c) != FL_STATUS_OK || fl_controller_integral_n(c) != 0.0) return fail("reset");
    if (fl_controller_reset_at(c, q, n - 1) != FL_STATUS_WRONG_LENGTH) return fail("reset_at with a short q");
    if (strlen(fl_status_message(FL_STATUS_SINGULAR)) < 10) return fail("status message");
    fl_controller_free(c);
    fl_controller_free(NULL);
    printf("replay: %ld steps, every check passed; fl_controller_step took %.0f ns per call on average\n", steps,
           step_ns / (double)steps);
    return 0;
}
