//! A one-node Slurm cluster on localhost for the tests of scripts/slurm/: munged, slurmctld and
//! slurmd from Debian's packages, a slurm.conf written here, every file in a private folder and
//! on free ports, so that it disturbs nothing else on the machine. The daemons are children of
//! the test; dropping the [`Cluster`] (the test passed or panicked) cancels its jobs and stops
//! them. Waiting on a job is bounded, and a failed job, a dependency that can never be met or
//! a drained node ends the wait with the scheduler's reason and the end of the job's log.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::{forcelab_bin, repo_root};

/// The daemons and client commands the cluster needs.
const PROGRAMS: [&str; 7] = [
    "munged",
    "slurmctld",
    "slurmd",
    "sbatch",
    "scontrol",
    "sinfo",
    "scancel",
];

/// Why the cluster cannot run here, or None when it can: the programs are installed and this
/// is root (slurmd starts each job as its user, which needs root).
pub fn unavailable() -> Option<String> {
    for p in PROGRAMS {
        let found = Command::new("sh")
            .args(["-c", &format!("command -v {p}")])
            .stdout(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !found {
            return Some(format!(
                "{p} is not installed (scripts/setup.sh installs munge, slurmctld, slurmd and slurm-client)"
            ));
        }
    }
    let uid = Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    match uid {
        Ok(u) if u == "0" => None,
        Ok(u) => Some(format!("slurmd must run as root to start jobs, and this is uid {u}")),
        Err(e) => Some(format!("cannot run id: {e}")),
    }
}

/// One job's (or array task's) line of `scontrol -o show job`, as key=value pairs.
#[derive(Debug)]
pub struct JobInfo {
    fields: Vec<(String, String)>,
}

impl JobInfo {
    fn parse(line: &str) -> Self {
        let fields = line
            .split_whitespace()
            .filter_map(|kv| kv.split_once('='))
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        Self { fields }
    }

    /// A field's value ("" when absent).
    pub fn get(&self, key: &str) -> &str {
        self.fields
            .iter()
            .find(|(k, _)| k == key)
            .map_or("", |(_, v)| v.as_str())
    }

    fn describe(&self) -> String {
        let task = match self.get("ArrayTaskId") {
            "" => String::new(),
            t => format!(" (array task {t})"),
        };
        format!(
            "job {}{task} is {}: reason {}, exit code {}",
            self.get("JobId"),
            self.get("JobState"),
            self.get("Reason"),
            self.get("ExitCode")
        )
    }
}

/// The end of a file, indented, or why it cannot be read.
pub fn tail(path: &Path, lines: usize) -> String {
    match std::fs::read_to_string(path) {
        Ok(text) => {
            let all: Vec<&str> = text.lines().collect();
            all[all.len().saturating_sub(lines)..]
                .iter()
                .map(|l| format!("    {l}\n"))
                .collect()
        }
        Err(e) => format!("    (cannot read {}: {e})\n", path.display()),
    }
}

/// A free TCP port on localhost (bound, then released).
fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("cannot bind a port: {e}"));
    l.local_addr().map(|a| a.port()).unwrap_or_else(|e| panic!("{e}"))
}

/// The running cluster.
pub struct Cluster {
    /// The private folder with slurm.conf, the daemons' state and logs.
    pub dir: PathBuf,
    conf: PathBuf,
    node: String,
    daemons: Vec<(&'static str, Child, PathBuf)>,
}

impl Cluster {
    /// Starts munged, slurmctld and slurmd, with `extra_conf` appended to slurm.conf (e.g.
    /// `SchedulerParameters=...`; "" for Slurm's defaults), and waits (at most 60 s) for the
    /// node to be idle.
    pub fn start_with(name: &str, extra_conf: &str) -> Self {
        // A short folder under /tmp: munge's socket path must fit a Unix socket address.
        let dir = std::env::temp_dir().join(format!("forcelab-slurm-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for sub in ["munge", "state", "spool", "log"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        }
        let mut cluster = Self {
            conf: dir.join("slurm.conf"),
            node: short_hostname(),
            dir,
            daemons: Vec::new(),
        };
        cluster.start_munge();
        cluster.write_conf(extra_conf);
        let conf = cluster.conf.clone();
        let conf = conf.to_string_lossy();
        cluster.spawn("slurmctld", &["-D", "-i", "-f", &conf]);
        cluster.spawn("slurmd", &["-D", "-f", &conf, "-N", &cluster.node.clone()]);
        cluster.wait_idle(Duration::from_secs(60));
        cluster
    }

    fn start_munge(&mut self) {
        use std::os::unix::fs::PermissionsExt;
        let munge = self.dir.join("munge");
        let key = munge.join("munge.key");
        // The key only has to be shared by this machine's daemons and clients: any 1 KiB.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64 ^ u64::from(std::process::id());
        let bytes: Vec<u8> = (0..1024)
            .map(|_| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                (state >> 56) as u8
            })
            .collect();
        std::fs::write(&key, bytes).unwrap_or_else(|e| panic!("{}: {e}", key.display()));
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o400)).unwrap_or_else(|e| panic!("{e}"));
        std::fs::set_permissions(&munge, std::fs::Permissions::from_mode(0o711)).unwrap_or_else(|e| panic!("{e}"));
        let arg = |flag: &str, file: &str| format!("--{flag}={}", munge.join(file).display());
        let socket = self.socket();
        self.spawn(
            "munged",
            &[
                "--foreground",
                "--force",
                &format!("--socket={}", socket.display()),
                &arg("key-file", "munge.key"),
                &arg("pid-file", "munged.pid"),
                &arg("seed-file", "munged.seed"),
                &arg("log-file", "munged.log"),
            ],
        );
        let t0 = Instant::now();
        while !socket.exists() {
            self.check_alive();
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "munged did not create {} in 20 s:\n{}",
                socket.display(),
                self.logs()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn socket(&self) -> PathBuf {
        self.dir.join("munge").join("munge.socket")
    }

    fn write_conf(&self, extra_conf: &str) {
        let d = |sub: &str| self.dir.join(sub).display().to_string();
        let cpus = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        let conf = format!(
            "# Written by tests/slurm_cluster.rs: a one-node cluster on localhost.
ClusterName=forcelab-test
SlurmctldHost={node}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={d_port}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={socket}
SlurmUser=root
SlurmdUser=root
StateSaveLocation={state}
SlurmdSpoolDir={spool}
SlurmctldPidFile={log}/slurmctld.pid
SlurmdPidFile={log}/slurmd.pid
SlurmctldLogFile={log}/slurmctld.log
SlurmdLogFile={log}/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
ReturnToService=2
MinJobAge=3600
NodeName={node} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
{extra_conf}
",
            node = self.node,
            ctld_port = free_port(),
            d_port = free_port(),
            socket = self.socket().display(),
            state = d("state"),
            spool = d("spool"),
            log = d("log"),
        );
        std::fs::write(&self.conf, conf).unwrap_or_else(|e| panic!("{}: {e}", self.conf.display()));
    }

    fn spawn(&mut self, program: &'static str, args: &[&str]) {
        let out = self.dir.join("log").join(format!("{program}.out"));
        let file = std::fs::File::create(&out).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
        let err = file.try_clone().unwrap_or_else(|e| panic!("{e}"));
        let child = Command::new(program)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .stdin(Stdio::null())
            .stdout(file)
            .stderr(err)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {program}: {e}"));
        self.daemons.push((program, child, out));
    }

    /// Panics, with the logs, when a daemon has exited.
    fn check_alive(&mut self) {
        for (name, child, _) in &mut self.daemons {
            if let Ok(Some(status)) = child.try_wait() {
                let name = *name;
                panic!("{name} exited ({status}):\n{}", self.logs());
            }
        }
    }

    /// The end of every daemon's output, for a failure message.
    pub fn logs(&self) -> String {
        self.daemons
            .iter()
            .map(|(name, _, out)| format!("  {name} ({}):\n{}", out.display(), tail(out, 15)))
            .collect()
    }

    /// A client command (sbatch, scontrol, ...) against this cluster.
    pub fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    fn output(&self, program: &str, args: &[&str]) -> Result<String, String> {
        let o = self
            .command(program)
            .args(args)
            .output()
            .map_err(|e| format!("cannot run {program}: {e}"))?;
        if o.status.success() {
            Ok(String::from_utf8_lossy(&o.stdout).into_owned())
        } else {
            Err(format!(
                "{program} {} failed ({}): {}",
                args.join(" "),
                o.status,
                String::from_utf8_lossy(&o.stderr).trim()
            ))
        }
    }

    /// A client command that must succeed; its standard output.
    pub fn run(&self, program: &str, args: &[&str]) -> String {
        self.output(program, args)
            .unwrap_or_else(|e| panic!("{e}\n{}", self.logs()))
    }

    /// The node's state and the reason it was given, e.g. ("idle", "none").
    pub fn node_state(&self) -> Result<(String, String), String> {
        let line = self.output("sinfo", &["-h", "-N", "-o", "%T|%E"])?;
        let (state, reason) = line.trim().split_once('|').unwrap_or((line.trim(), ""));
        Ok((state.to_string(), reason.to_string()))
    }

    fn wait_idle(&mut self, timeout: Duration) {
        let t0 = Instant::now();
        loop {
            self.check_alive();
            match self.node_state() {
                Ok((state, _)) if state == "idle" => return,
                Ok((state, reason))
                    if state.contains("drain")
                        || (state.starts_with("down") && t0.elapsed() > Duration::from_secs(10)) =>
                {
                    panic!("the node is {state}: {reason}\n{}", self.logs())
                }
                _ => {}
            }
            assert!(
                t0.elapsed() < timeout,
                "the node was not idle after {} s ({:?}):\n{}",
                timeout.as_secs(),
                self.node_state(),
                self.logs()
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// Every line of `scontrol -o show job JOB` (an array job: one per task).
    pub fn jobs(&self, job: &str) -> Result<Vec<JobInfo>, String> {
        let text = self.output("scontrol", &["-o", "show", "job", job])?;
        Ok(text
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(JobInfo::parse)
            .collect())
    }

    /// Waits until every task of `job` has completed, at most `timeout`. Err, with the
    /// scheduler's reason and the end of the job's log, when a task failed or was cancelled,
    /// when it waits on a dependency that can never be met, or when the node drained or went
    /// down; Err with the queue and the daemons' logs at the timeout.
    pub fn wait(&mut self, job: &str, timeout: Duration) -> Result<Vec<JobInfo>, String> {
        let t0 = Instant::now();
        loop {
            self.check_alive();
            let tasks = self.jobs(job)?;
            for t in &tasks {
                let state = t.get("JobState");
                let failed = [
                    "FAILED",
                    "CANCELLED",
                    "TIMEOUT",
                    "NODE_FAIL",
                    "OUT_OF_MEMORY",
                    "BOOT_FAIL",
                    "DEADLINE",
                ];
                if failed.contains(&state) || t.get("Reason") == "DependencyNeverSatisfied" {
                    return Err(format!(
                        "{}; its log {} ends:\n{}",
                        t.describe(),
                        t.get("StdOut"),
                        tail(Path::new(t.get("StdOut")), 10)
                    ));
                }
            }
            if !tasks.is_empty() && tasks.iter().all(|t| t.get("JobState") == "COMPLETED") {
                return Ok(tasks);
            }
            let (state, reason) = self.node_state()?;
            if state.contains("drain") || state.starts_with("down") || state.contains("fail") {
                let waiting: Vec<String> = tasks.iter().map(JobInfo::describe).collect();
                return Err(format!("the node is {state} ({reason}) while {}", waiting.join("; ")));
            }
            if t0.elapsed() > timeout {
                let queue = self.output("squeue", &["-a", "-o", "%i %T %r"]).unwrap_or_else(|e| e);
                return Err(format!(
                    "job {job} did not finish in {} s; the queue:\n{queue}\n{}",
                    timeout.as_secs(),
                    self.logs()
                ));
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

fn short_hostname() -> String {
    let o = Command::new("hostname")
        .output()
        .unwrap_or_else(|e| panic!("cannot run hostname: {e}"));
    let name = String::from_utf8_lossy(&o.stdout).trim().to_string();
    name.split('.').next().unwrap_or_default().to_string()
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // Cancel what is queued or running, give slurmd a moment to end its job steps, then
        // stop the daemons: a polite SIGTERM first, SIGKILL for whatever is still there.
        let _ = self
            .command("scancel")
            .args(["--quiet", "--full", "--user", "root"])
            .status();
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(10) {
            match self.output("squeue", &["-h", "-t", "RUNNING,COMPLETING"]) {
                Ok(q) if q.trim().is_empty() => break,
                Err(_) => break,
                _ => std::thread::sleep(Duration::from_millis(200)),
            }
        }
        for (_, child, _) in self.daemons.iter_mut().rev() {
            let _ = Command::new("kill").args(["-TERM", &child.id().to_string()]).status();
        }
        for (_, child, _) in self.daemons.iter_mut().rev() {
            let t0 = Instant::now();
            while t0.elapsed() < Duration::from_secs(5) && matches!(child.try_wait(), Ok(None)) {
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

// The jobs the tests and the throughput measurement submit.

/// The scenario every Slurm sweep here runs.
pub const SCENARIO: &str = "assets/scenarios/sweep-flat-wall.toml";
/// How long any one job may take here before the test fails with the queue and the logs.
pub const JOB_TIMEOUT: Duration = Duration::from_secs(180);

/// None (with the reason printed) when Slurm cannot run here and it is not required.
pub fn cluster(name: &str) -> Option<Cluster> {
    cluster_with(name, "")
}

/// [`cluster`] with more lines in its slurm.conf.
pub fn cluster_with(name: &str, extra_conf: &str) -> Option<Cluster> {
    if let Some(why) = unavailable() {
        let required = std::env::var_os("FORCELAB_REQUIRE_SLURM").is_some_and(|v| v == "1");
        assert!(
            !required,
            "FORCELAB_REQUIRE_SLURM=1 but the Slurm cluster cannot start: {why}"
        );
        eprintln!("cli_slurm: the Slurm tests check nothing here: {why}");
        return None;
    }
    Some(Cluster::start_with(name, extra_conf))
}

/// Runs scripts/slurm/submit-sweep.sh; (array job, merge job).
pub fn submit(cluster: &Cluster, out: &Path, grid: &[&str], shards: usize, extra: &[&str]) -> (String, String) {
    let mut args: Vec<String> = vec![
        "--scenario".into(),
        SCENARIO.into(),
        "--shards".into(),
        shards.to_string(),
        "--out".into(),
        out.display().to_string(),
        "--forcelab".into(),
        forcelab_bin().display().to_string(),
    ];
    for g in grid {
        args.extend(["--grid".to_string(), (*g).to_string()]);
    }
    args.extend(extra.iter().map(|s| (*s).to_string()));
    let o = cluster
        .command(repo_root().join("scripts/slurm/submit-sweep.sh").to_str().unwrap())
        .args(&args)
        .current_dir(repo_root())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        o.status.success(),
        "submit-sweep.sh failed: {stdout}{}\n{}",
        String::from_utf8_lossy(&o.stderr),
        cluster.logs()
    );
    let id = |key: &str| {
        stdout
            .lines()
            .find_map(|l| l.strip_prefix(key))
            .unwrap_or_else(|| panic!("no {key} in {stdout}"))
            .to_string()
    };
    (id("array_job="), id("merge_job="))
}

/// Waits for `job`, failing with the scheduler's reason and the logs.
pub fn wait_ok(cluster: &mut Cluster, job: &str) {
    if let Err(e) = cluster.wait(job, JOB_TIMEOUT) {
        panic!("{e}");
    }
}
