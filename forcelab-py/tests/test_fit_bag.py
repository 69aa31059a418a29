"""`forcelab fit` reads a ROS 2 bag in MCAP as it reads the CSV of the same log.

The bag is written by mcap-ros2-support (PyPI: the MCAP project's own ROS 2 writer, zstd chunks
as by default), not by ForceLab: `sensor_msgs/msg/JointState` and
`geometry_msgs/msg/WrenchStamped` at 1 kHz with header stamps on a clock that starts at 1000 s,
from the trace of a ForceLab run with hidden contact values (the log tests/cli_fit.rs fits).
The parameters from the bag equal those from the CSV to 1 %, also where the joint states' header
stamps are all zero (the bag's record times are used, and the report says so); a bag without
wrenches, with two joint-state topics and none chosen, or with some stamps zero and some not, is
refused by name."""

import csv
import json
import subprocess

import mcap_ros2.writer as mcap_ros2_writer
import pytest

TIME = """
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""
JOINT_STATE = """std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort""" + TIME
WRENCH_STAMPED = """std_msgs/Header header
geometry_msgs/Wrench wrench""" + TIME + """================================================================================
MSG: geometry_msgs/Wrench
geometry_msgs/Vector3 force
geometry_msgs/Vector3 torque
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"""


def scenarios(repo, tmp_path):
    """The prior and the truth of tests/cli_fit.rs (stiffness a third of the prior's, damping
    150 N s/m, the table 0.8 mm higher, another sensor bias)."""
    shipped = (repo / "assets" / "scenarios" / "puma-flat-surface.toml").read_text()
    prior = shipped.replace("cutoff_hz = 100.0", "# no low-pass").replace("duration_s = 30.0", "duration_s = 12.0")
    truth = (prior.replace("stiffness_n_per_m = 100000.0 }", "stiffness_n_per_m = 33000.0 }\ndamping_n_s_per_m = 150.0")
             .replace("origin_m = [0.575, -0.15, 0.50]", "origin_m = [0.575, -0.15, 0.5008]")
             .replace("bias_n = [0.1, -0.1, 0.2]", "bias_n = [0.3, -0.2, 0.25]"))
    assert truth.count("33000") == 1
    (tmp_path / "prior.toml").write_text(prior)
    (tmp_path / "truth.toml").write_text(truth)
    return tmp_path / "prior.toml", tmp_path / "truth.toml"


def stamp(t):
    sec = int(t)
    return {"sec": sec, "nanosec": int(round((t - sec) * 1e9))}


def write_bag(path, rows, joints, topics=("/joint_states",), wrenches=True, zero_joint_stamps=()):
    """`zero_joint_stamps`: the joint states (by index, or "all") whose header stamp is left at
    zero, as some drivers do; the bag's record time stays the true time."""
    with open(path, "wb") as f:
        writer = mcap_ros2_writer.Writer(f)
        js = writer.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE)
        ws = writer.register_msgdef("geometry_msgs/msg/WrenchStamped", WRENCH_STAMPED)
        for k, row in enumerate(rows):
            t = 1000.0 + float(row["time_s"])
            ns = int(round(t * 1e9))
            header = {"stamp": stamp(t), "frame_id": ""}
            unstamped = zero_joint_stamps == "all" or k in zero_joint_stamps
            joint_header = {"stamp": stamp(0.0), "frame_id": ""} if unstamped else header
            # A gripper's joint the arm's URDF does not have, first: the reader picks by name.
            state = {
                "header": joint_header,
                "name": ["gripper_finger"] + joints,
                "position": [0.01] + [float(row[f"q_{j}_rad"]) for j in range(len(joints))],
                "velocity": [],
                "effort": [0.0] + [float(row[f"tau_{j}_n_m"]) for j in range(len(joints))],
            }
            for topic in topics:
                writer.write_message(topic, js, state, log_time=ns, publish_time=ns, sequence=k)
            if wrenches:
                force = {"x": float(row["force_x_n"]), "y": float(row["force_y_n"]), "z": float(row["force_z_n"])}
                wrench = {"header": header, "wrench": {"force": force, "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}
                writer.write_message("/ft_sensor/wrench", ws, wrench, log_time=ns, publish_time=ns, sequence=k)
        writer.finish()


def fit(forcelab_bin, log, prior, notes=None):
    out = subprocess.run([str(forcelab_bin), "fit", str(log), "--scenario", str(prior), "--json"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    if notes is not None:
        notes.extend(report["log_notes"])
    return {p["name"]: p for p in report["parameters"]}


def test_a_bag_fits_as_its_csv_does_and_bad_bags_are_refused_by_name(repo, tmp_path, forcelab_bin):
    prior, truth = scenarios(repo, tmp_path)
    trace = tmp_path / "truth.csv"
    subprocess.run([str(forcelab_bin), "run", str(truth), "--csv", str(trace)], check=True, capture_output=True)
    with open(trace) as f:
        rows = list(csv.DictReader(f))
    joints = [f"joint{j}" for j in range(1, 7)]
    bag = tmp_path / "truth.mcap"
    write_bag(bag, rows, joints)

    from_csv = fit(forcelab_bin, trace, prior)
    notes = []
    from_bag = fit(forcelab_bin, bag, prior, notes)
    assert notes == [], notes
    # Joint states whose header stamps are all zero: both streams timed by the bag's record
    # times (here the true times), said in the report's notes.
    unstamped = tmp_path / "unstamped.mcap"
    write_bag(unstamped, rows, joints, zero_joint_stamps="all")
    unstamped_notes = []
    from_unstamped = fit(forcelab_bin, unstamped, prior, unstamped_notes)
    assert len(unstamped_notes) == 1 and "the joint states do not carry header stamps" in unstamped_notes[0], unstamped_notes
    assert from_csv.keys() == from_bag.keys() == from_unstamped.keys()
    for other in (from_bag, from_unstamped):
        for name, p in from_csv.items():
            b = other[name]
            assert b["identifiable"] == p["identifiable"], (name, p, b)
            if p["identifiable"] and name != "sensor_delay_s":
                scale = max(abs(p["value"]), 1e-9)
                assert abs(b["value"] - p["value"]) <= 0.01 * scale + 1e-6, (name, p["value"], b["value"])
    # Some stamps zero and some not: refused, naming the first zero one.
    mixed = tmp_path / "mixed.mcap"
    write_bag(mixed, rows[:50], joints, zero_joint_stamps=(7, 9))
    out = subprocess.run([str(forcelab_bin), "fit", str(mixed), "--scenario", str(prior)], capture_output=True, text=True)
    assert out.returncode != 0, out.stdout
    assert "mixed.mcap" in out.stderr and "2 of the 50 sensor_msgs/msg/JointState messages have a zero header stamp (the first: message 7)" in out.stderr, out.stderr
    # The truth, as tests/cli_fit.rs checks it from the CSV.
    assert abs(from_bag["environment.contact.stiffness"]["value"] - 33000.0) < 330.0
    assert abs(from_bag["surface_offset_m"]["value"] - 0.0008) < 8e-6

    no_wrench = tmp_path / "no_wrench.mcap"
    write_bag(no_wrench, rows[:50], joints, wrenches=False)
    out = subprocess.run([str(forcelab_bin), "fit", str(no_wrench), "--scenario", str(prior)],
                         capture_output=True, text=True)
    assert out.returncode != 0
    assert "no_wrench.mcap" in out.stderr and "no geometry_msgs/msg/WrenchStamped messages" in out.stderr, out.stderr
    two = tmp_path / "two.mcap"
    write_bag(two, rows[:50], joints, topics=("/a/joint_states", "/b/joint_states"))
    out = subprocess.run([str(forcelab_bin), "fit", str(two), "--scenario", str(prior)], capture_output=True, text=True)
    assert out.returncode != 0 and "choose one with --joint-topic" in out.stderr, out.stderr
    out = subprocess.run([str(forcelab_bin), "fit", str(two), "--scenario", str(prior), "--joint-topic", "/a/joint_states"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


def test_forcelab_fit_gives_the_clis_report_and_refuses_bad_logs(repo, tmp_path, forcelab_bin):
    import forcelab

    prior, truth = scenarios(repo, tmp_path)
    trace = tmp_path / "truth.csv"
    subprocess.run([str(forcelab_bin), "run", str(truth), "--csv", str(trace)], check=True, capture_output=True)
    fitted = tmp_path / "fitted.toml"
    result = forcelab.fit(trace, prior, out=fitted)
    cli = subprocess.run([str(forcelab_bin), "fit", str(trace), "--scenario", str(prior), "--json"],
                         capture_output=True, text=True, check=True)
    assert result["parameters"] == json.loads(cli.stdout)["parameters"]
    assert fitted.read_text() == result["fitted_scenario"]
    assert result["fitted_scenario"].startswith("# Fitted by `forcelab fit`")
    k = next(p for p in result["parameters"] if p["name"] == "environment.contact.stiffness")
    assert k["identifiable"] and abs(k["value"] - 33000.0) < 330.0
    assert result["stage"].startswith("output error")
    first = forcelab.fit(trace, prior, equation_error_only=True)
    cli = subprocess.run([str(forcelab_bin), "fit", str(trace), "--scenario", str(prior), "--json", "--equation-error-only"],
                         capture_output=True, text=True, check=True)
    assert first["stage"].startswith("equation error") and first["parameters"] == json.loads(cli.stdout)["parameters"]

    bad = tmp_path / "bad.csv"
    bad.write_text(trace.read_text().replace("\n0.001,", "\n0.001x,", 1))
    with pytest.raises(forcelab.ForceLabError, match=r"bad.csv:3: column `time_s` is `0.001x`; expected a number"):
        forcelab.fit(bad, prior)
    with pytest.raises(forcelab.ForceLabError, match="--fix nope: not a fitted parameter"):
        forcelab.fit(trace, prior, fix=["nope"])
    with pytest.raises(forcelab.ForceLabError, match="rate filter's cut-off is 0"):
        forcelab.fit(trace, prior, rate_cutoff_hz=0.0)
    s = forcelab.Scenario.load(prior)
    s.set("controller.gamma", 0.1)
    with pytest.raises(ValueError, match="the prior is the scenario as written"):
        forcelab.fit(trace, s)
