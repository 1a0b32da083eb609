//! `rgvlmd play`: executes a NAO export on a robot through the `qi` Python SDK, in a virtual
//! environment this command creates on first use.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use engine::robot::{Nao, ensure_safe_for, parse_export};

/// The runner script, embedded so the binary needs no files beside it.
const RUNNER: &str = include_str!("../../assets/nao/play_runner.py");

/// The `qi` release whose cp311 wheel is known to work.
const QI_REQUIREMENT: &str = "qi==3.1.5";

/// The cache folder shared with `scripts/setup.sh`.
fn cache_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("RGVLMD_CACHE") {
        return PathBuf::from(dir);
    }
    let home = std::env::var_os("HOME")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir);
    home.join(".cache/rgvlmd")
}

fn imports_qi(python: &Path) -> bool {
    Command::new(python)
        .args(["-c", "import qi"])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// A Python interpreter that can `import qi`: `RGVLMD_QI_PYTHON`, or the project's virtual
/// environment, created and provisioned here when missing.
pub fn qi_python() -> Result<PathBuf> {
    if let Some(python) = std::env::var_os("RGVLMD_QI_PYTHON") {
        let python = PathBuf::from(python);
        if !imports_qi(&python) {
            bail!("RGVLMD_QI_PYTHON={} cannot import qi", python.display());
        }
        return Ok(python);
    }
    let venv = cache_dir().join("venv");
    let python = venv.join("bin/python");
    if imports_qi(&python) {
        return Ok(python);
    }
    if !python.exists() {
        eprintln!("play: creating a Python environment in {}", venv.display());
        let status = Command::new("python3")
            .args(["-m", "venv"])
            .arg(&venv)
            .status()
            .context("cannot run python3 to create a virtual environment (install python3 and python3-venv)")?;
        if !status.success() {
            bail!("python3 -m venv {} failed", venv.display());
        }
    }
    eprintln!("play: installing {QI_REQUIREMENT} (wheels exist for CPython 3.8 to 3.12 on x86_64)");
    let status = Command::new(&python)
        .args([
            "-m",
            "pip",
            "install",
            "-q",
            "--disable-pip-version-check",
            QI_REQUIREMENT,
        ])
        .status()
        .context("cannot run pip")?;
    if !status.success() || !imports_qi(&python) {
        bail!("could not install {QI_REQUIREMENT} into {}", venv.display());
    }
    Ok(python)
}

/// Checks `file` against NAO's limits, then executes it on the robot at `url`.
pub fn play(file: &Path, url: &str) -> Result<()> {
    if !url.starts_with("tcp://") && !url.starts_with("tcps://") {
        bail!("robot address must look like tcp://HOST:9559, found {url:?}");
    }
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let (trajectory, format) = parse_export(&text, &file.display().to_string())?;
    let nao = Nao::embedded()?;
    ensure_safe_for(&nao, &trajectory, format)?;
    let python = qi_python()?;
    let runner = tempfile::Builder::new()
        .prefix("rgvlmd-play")
        .suffix(".py")
        .tempfile()?;
    std::fs::write(runner.path(), RUNNER)?;
    println!(
        "play: {} keys over {:.2} s ({format:?}) -> {url}",
        trajectory.times().len(),
        trajectory.duration()
    );
    let out = Command::new(&python)
        .arg(runner.path())
        .arg(url)
        .arg(file)
        .output()
        .context("cannot run the qi runner")?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        let stderr = String::from_utf8_lossy(&out.stderr);
        let reason: Vec<&str> = stderr.lines().filter(|l| !l.starts_with('[')).collect();
        bail!("delivery to {url} failed: {}", reason.join(" "));
    }
    match stdout.lines().find_map(|l| l.strip_prefix("RGVLMD_PLAYED")) {
        Some(summary) => println!("play: delivered {summary}"),
        None => bail!("the qi runner finished without reporting delivery"),
    }
    Ok(())
}
