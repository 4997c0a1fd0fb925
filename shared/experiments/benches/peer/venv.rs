//! A Python venv under the target directory with pinned PyPI packages, made on first use and
//! checked by a probe script: shared by the peer benches (CasADi for stage 3, OR-Tools for
//! stage 2). Without python3, pip or the network a bench prints SKIPPED and why.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The workspace's target directory: CARGO_TARGET_DIR, else the first ancestor of this
/// executable (target/release/deps/<bench>-…) that holds cargo's CACHEDIR.TAG.
pub(crate) fn target_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("CARGO_TARGET_DIR") {
        return PathBuf::from(d);
    }
    let exe = std::env::current_exe().expect("the bench's own path");
    exe.ancestors()
        .find(|p| p.join("CACHEDIR.TAG").exists())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| {
            exe.ancestors()
                .nth(3)
                .expect("target/…/deps/exe")
                .to_path_buf()
        })
}

pub(crate) fn skip(reason: &str) -> ! {
    println!("SKIPPED: {reason}");
    std::process::exit(0);
}

/// How [`ensure`] says that the packages installed but their probe failed.
pub(crate) const PROBE_FAILS: &str = "its probe fails";

/// `target/tmp/NAME`'s python, with `packages` (pip requirement strings) installed and
/// `probe` (Python source, run in `scratch`) passing; made or completed when it does not.
pub(crate) fn ensure(
    target: &Path,
    name: &str,
    packages: &[&str],
    probe: &str,
    scratch: &Path,
) -> Result<PathBuf, String> {
    let venv = target.join("tmp").join(name);
    let py = venv.join("bin").join("python");
    let ok = |py: &Path| {
        Command::new(py)
            .args(["-c", probe])
            .current_dir(scratch)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    };
    if py.exists() && ok(&py) {
        return Ok(py);
    }
    let python3 = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    if !Command::new(&python3)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
    {
        return Err(format!("no {python3} on PATH"));
    }
    std::fs::create_dir_all(venv.parent().expect("tmp")).map_err(|e| e.to_string())?;
    if !py.exists() {
        eprintln!("peer: creating {}", venv.display());
        let out = Command::new(&python3)
            .args(["-m", "venv"])
            .arg(&venv)
            .output()
            .map_err(|e| e.to_string())?;
        if !out.status.success() {
            return Err(format!(
                "{python3} -m venv failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
    }
    let wanted = packages.join(" ");
    eprintln!("peer: pip install {wanted} into {}", venv.display());
    let out = Command::new(&py)
        .args([
            "-m",
            "pip",
            "install",
            "--disable-pip-version-check",
            "--quiet",
        ])
        .args(packages)
        .output()
        .map_err(|e| format!("pip: {e}"))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "pip install {wanted} failed: {}",
            err.trim().lines().last().unwrap_or("")
        ));
    }
    if !ok(&py) {
        return Err(format!("{wanted} installed but {PROBE_FAILS}"));
    }
    Ok(py)
}
