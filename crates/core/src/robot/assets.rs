//! Robot descriptions from the PyPI wheel `example-robot-data` (BSD-3-Clause; Unitree G1, Talos,
//! Romeo, iCub, ...), installed into the per-user cache on first use, like libtorch: `pip
//! download --no-deps`, then its `share/example-robot-data/` folder unpacked.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::process::Command;

/// The wheel's version (its URDFs are what the maps in `urdf/` are written against).
pub const EXAMPLE_ROBOT_DATA_VERSION: &str = "6.0.0";
/// Prefix of a map's `urdf:` naming a file of that wheel: `example-robot-data:robots/...`.
pub const EXAMPLE_ROBOT_DATA_PREFIX: &str = "example-robot-data:";
/// Environment variable naming an unpacked `share/example-robot-data` folder to use instead.
pub const EXAMPLE_ROBOT_DATA_ENV: &str = "REINDIFFUSE_EXAMPLE_ROBOT_DATA";

/// The per-user cache: `$REINDIFFUSE_CACHE` or `~/.cache/reindiffuse`.
pub fn cache_dir() -> Result<PathBuf> {
    if let Some(c) = std::env::var_os("REINDIFFUSE_CACHE") {
        return Ok(PathBuf::from(c));
    }
    let home = std::env::var_os("HOME").context("HOME is not set (or set REINDIFFUSE_CACHE)")?;
    Ok(PathBuf::from(home).join(".cache/reindiffuse"))
}

/// The `share/example-robot-data` folder (holding `robots/`), installed if missing.
pub fn example_robot_data() -> Result<PathBuf> {
    if let Some(d) = std::env::var_os(EXAMPLE_ROBOT_DATA_ENV) {
        let d = PathBuf::from(d);
        if !d.join("robots").is_dir() {
            bail!(
                "{EXAMPLE_ROBOT_DATA_ENV}={} has no robots/ folder",
                d.display()
            );
        }
        return Ok(d);
    }
    let dir = cache_dir()?.join(format!("example-robot-data-{EXAMPLE_ROBOT_DATA_VERSION}"));
    // One install at a time in this process (test threads); across processes the atomic rename
    // of a per-process temporary folder decides, and the loser keeps the winner's copy.
    static INSTALL: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = INSTALL.lock().unwrap_or_else(|e| e.into_inner());
    if !dir.join("robots").is_dir() {
        install(&dir)?;
    }
    Ok(dir)
}

/// Downloads the wheel with pip and unpacks its share folder into `dir` (through a temporary
/// folder renamed into place, so an interrupted install leaves nothing half-written there).
fn install(dir: &PathBuf) -> Result<()> {
    let tmp = dir.with_extension(format!("tmp{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(tmp.join("whl"))?;
    eprintln!(
        "robot: installing example-robot-data=={EXAMPLE_ROBOT_DATA_VERSION} (PyPI, 131 MB) into {}",
        dir.display()
    );
    let spec = format!("example-robot-data=={EXAMPLE_ROBOT_DATA_VERSION}");
    let status = Command::new("python3")
        .args([
            "-m",
            "pip",
            "download",
            "-q",
            "--disable-pip-version-check",
            "--no-deps",
        ])
        .arg("-d")
        .arg(tmp.join("whl"))
        .arg(&spec)
        .status()
        .context("running python3 -m pip (needed once to fetch example-robot-data)")?;
    if !status.success() {
        bail!("pip download {spec} failed ({status})");
    }
    // Python's zipfile: the wheel is a zip, and python3 is already needed for pip.
    let unpack = r#"
import glob, os, sys, zipfile
tmp = sys.argv[1]
whl = glob.glob(os.path.join(tmp, "whl", "*.whl"))[0]
key = "share/example-robot-data/"
with zipfile.ZipFile(whl) as z:
    for n in z.namelist():
        if key in n and not n.endswith("/"):
            dst = os.path.join(tmp, "out", n.split(key, 1)[1])
            os.makedirs(os.path.dirname(dst), exist_ok=True)
            with open(dst, "wb") as f:
                f.write(z.read(n))
"#;
    let status = Command::new("python3")
        .args(["-c", unpack])
        .arg(&tmp)
        .status()?;
    if !status.success() || !tmp.join("out/robots").is_dir() {
        bail!("unpacking the example-robot-data wheel failed ({status})");
    }
    let renamed = std::fs::rename(tmp.join("out"), dir);
    let _ = std::fs::remove_dir_all(&tmp);
    match renamed {
        Ok(()) => Ok(()),
        // Another process finished first.
        Err(_) if dir.join("robots").is_dir() => Ok(()),
        Err(e) => Err(e).with_context(|| format!("installing into {}", dir.display())),
    }
}
