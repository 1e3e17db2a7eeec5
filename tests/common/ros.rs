//! The harness of the node tests (`tests/ros_node.rs`): `motion_node` as a child process, the
//! Python peers (`tests/py/ros_peer.py`: rclpy and Cyclone DDS), the loopback-only network
//! namespace guard and the slots that bound how many nodes run at once. [`Harness`] binds one
//! test's domain, peer Python and slot, so a test reads `let Some(h) = Harness::with_python(61)
//! else { return };` and then `h.start(..)`, `h.peer(..)`.
use serde_json::Value;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// The committed humanoid URDF the node drives by default.
pub fn urdf_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/humanoid.urdf")
}

/// The URDF's movable (non-fixed) joints in file order, read independently of the node.
pub fn movable_joints() -> Vec<String> {
    let robot = urdf_rs::read_file(urdf_path()).expect("urdf/humanoid.urdf parses");
    robot
        .joints
        .iter()
        .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
        .map(|j| j.name.clone())
        .collect()
}

/// The URDF's root link (the one link no joint has as its child).
pub fn root_link() -> String {
    let robot = urdf_rs::read_file(urdf_path()).expect("urdf/humanoid.urdf parses");
    let children: Vec<&str> = robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    let roots: Vec<&String> = robot
        .links
        .iter()
        .map(|l| &l.name)
        .filter(|l| !children.contains(&l.as_str()))
        .collect();
    assert_eq!(roots.len(), 1, "{roots:?}");
    roots[0].clone()
}

/// The test venv's Python (`REINDIFFUSE_PYTHON`), or `None` with the reason printed.
pub fn python() -> Option<String> {
    match std::env::var("REINDIFFUSE_PYTHON") {
        Ok(p) if !p.is_empty() => Some(p),
        _ => {
            eprintln!("skipped: REINDIFFUSE_PYTHON is unset (the rclpy/cyclonedds peers run in that venv)");
            None
        }
    }
}

/// True when this process has no network interface but loopback (the test netns). DDS tests
/// refuse to run elsewhere so discovery traffic never leaves the machine.
pub fn in_loopback_netns() -> bool {
    let Ok(dev) = std::fs::read_to_string("/proc/net/dev") else {
        return false;
    };
    let ifaces: Vec<&str> = dev
        .lines()
        .skip(2)
        .filter_map(|l| l.split(':').next())
        .map(str::trim)
        .collect();
    ifaces.iter().all(|i| *i == "lo")
}

/// How many node tests run at once. Each starts a node and Python peers with their DDS
/// participants; all of them at once on a 2-core machine starve the reliable writers'
/// heartbeat / retransmission timers (the flood test lost one of its 45 results that way).
pub const CONCURRENT_NODE_TESTS: usize = 3;

/// A slot among the [`CONCURRENT_NODE_TESTS`], held for the test's lifetime.
pub struct Slot;

static SLOTS: (std::sync::Mutex<usize>, std::sync::Condvar) =
    (std::sync::Mutex::new(0), std::sync::Condvar::new());

impl Slot {
    pub fn take() -> Slot {
        let (lock, freed) = &SLOTS;
        let mut busy = lock.lock().unwrap_or_else(|e| e.into_inner());
        while *busy >= CONCURRENT_NODE_TESTS {
            busy = freed.wait(busy).unwrap_or_else(|e| e.into_inner());
        }
        *busy += 1;
        Slot
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        let (lock, freed) = &SLOTS;
        *lock.lock().unwrap_or_else(|e| e.into_inner()) -= 1;
        freed.notify_one();
    }
}

/// A test slot inside the loopback-only network namespace; `None` (skip, with the reason
/// printed) outside it.
pub fn guard() -> Option<Slot> {
    if !in_loopback_netns() {
        eprintln!("skipped: not inside a loopback-only network namespace (run `bash scripts/test.sh --test ros_node`)");
        return None;
    }
    Some(Slot::take())
}

/// A running `motion_node` (killed on drop).
pub struct NodeProc {
    /// The node process.
    pub child: Child,
    _dir: tempfile::TempDir,
    stderr_path: PathBuf,
}

impl NodeProc {
    pub fn start(domain: u32, extra: &[&str]) -> NodeProc {
        Self::start_with(domain, extra, &[])
    }

    /// [`NodeProc::start`] with more ROS arguments (`-r from:=to`) after the parameters.
    pub fn start_with(domain: u32, extra: &[&str], ros_args: &[&str]) -> NodeProc {
        let dir = tempfile::tempdir().unwrap();
        let urdf = urdf_path();
        let stderr_path = dir.path().join("node.err");
        let mut args = vec![
            "--ros-args".to_string(),
            "--params-file".into(),
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("params/motion_node.yaml")
                .display()
                .to_string(),
            "-p".into(),
            format!("urdf_path:={}", urdf.display()),
            // The stand-in generator unless a test names a model (a later -p wins).
            "-p".into(),
            "model_path:=''".into(),
        ];
        for e in extra {
            args.push("-p".into());
            args.push(e.to_string());
        }
        args.extend(ros_args.iter().map(|a| a.to_string()));
        let child = Command::new(env!("CARGO_BIN_EXE_motion_node"))
            .args(&args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&stderr_path).unwrap())
            .spawn()
            .expect("start motion_node");
        NodeProc {
            child,
            _dir: dir,
            stderr_path,
        }
    }

    /// SIGTERM, then the exit status and the node's log.
    pub fn stop(mut self) -> (std::process::ExitStatus, String) {
        let pid = self.child.id().to_string();
        Command::new("kill").args(["-TERM", &pid]).status().unwrap();
        let status = self.child.wait().unwrap();
        let mut log = String::new();
        std::fs::File::open(&self.stderr_path)
            .unwrap()
            .read_to_string(&mut log)
            .unwrap();
        (status, log)
    }
}

impl Drop for NodeProc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs `tests/py/ros_peer.py ARGS` on `domain`; it must succeed; its last line's JSON.
pub fn peer(py: &str, domain: u32, args: &[&str]) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/ros_peer.py");
    let out = Command::new(py)
        .arg(&script)
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .expect("run the python peer");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "peer {args:?} failed: {}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(stdout.lines().last().unwrap_or(""))
        .unwrap_or_else(|e| panic!("peer output {stdout}: {e}"))
}

/// `times` are `points` trajectory times at 20 fps from 0.
pub fn times_ok(times: &[Value], points: usize) {
    assert_eq!(times.len(), points);
    for (i, t) in times.iter().enumerate() {
        let t = t.as_f64().unwrap();
        assert!(
            (t - i as f64 / 20.0).abs() < 1e-6,
            "point {i} at {t} s, not {} (20 fps)",
            i as f64 / 20.0
        );
    }
}

/// Every entry of the peer's count array `counts` (one count per trajectory point) equals `n`.
pub fn all_counts(counts: &Value, n: Option<u64>) -> bool {
    counts
        .as_array()
        .unwrap_or_else(|| panic!("not an array of counts: {counts}"))
        .iter()
        .all(|c| c.as_u64() == n)
}

/// `reindiffuse goal "a person walks forward" --wait --json --duration-s 3 EXTRA` on domain
/// `domain`: it must succeed; its JSON result.
pub fn goal_cli(domain: u32, extra: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_reindiffuse"))
        .args([
            "goal",
            "a person walks forward",
            "--wait",
            "--json",
            "--duration-s",
            "3",
        ])
        .args(extra)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_LOCALHOST_ONLY", "1")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "goal CLI failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// One node test's set-up: its ROS_DOMAIN_ID (each test has its own, so they run in parallel),
/// its slot among the [`CONCURRENT_NODE_TESTS`] and, for tests with Python peers, the peers'
/// Python.
pub struct Harness {
    /// The test's DDS domain.
    pub domain: u32,
    /// The peers' Python (`REINDIFFUSE_PYTHON`), when the test asked for it.
    pub py: String,
    _slot: Slot,
}

impl Harness {
    /// A test with Python peers, inside the loopback-only network namespace: `None` (skip, with
    /// the reason printed) without `REINDIFFUSE_PYTHON` or outside the namespace.
    pub fn with_python(domain: u32) -> Option<Harness> {
        let py = python()?;
        let slot = guard()?;
        Some(Harness {
            domain,
            py,
            _slot: slot,
        })
    }

    /// A test without Python peers (the node and the `reindiffuse goal` CLI only), inside the
    /// namespace; `None` (skip) outside it.
    pub fn new(domain: u32) -> Option<Harness> {
        let slot = guard()?;
        Some(Harness {
            domain,
            py: String::new(),
            _slot: slot,
        })
    }

    /// Starts the node on the test's domain with `-p` parameters `extra`.
    pub fn start(&self, extra: &[&str]) -> NodeProc {
        NodeProc::start(self.domain, extra)
    }

    /// [`Harness::start`] with more ROS arguments (`-r from:=to`) after the parameters.
    pub fn start_with(&self, extra: &[&str], ros_args: &[&str]) -> NodeProc {
        NodeProc::start_with(self.domain, extra, ros_args)
    }

    /// Runs the Python peer with `args` on the test's domain ([`peer`]).
    pub fn peer(&self, args: &[&str]) -> Value {
        assert!(
            !self.py.is_empty(),
            "Harness::new has no Python: use Harness::with_python"
        );
        peer(&self.py, self.domain, args)
    }

    /// `reindiffuse goal "a person walks forward" --wait --json --duration-s 3 EXTRA` on the
    /// test's domain ([`goal_cli`]).
    pub fn goal_cli(&self, extra: &[&str]) -> Value {
        goal_cli(self.domain, extra)
    }
}
