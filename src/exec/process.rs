//! Running an external program (YADE, LIGGGHTS on a deck): in its folder, stdin closed, stdout and
//! stderr together in one log file, killed after a wall-clock limit. Used by the `command` task of a
//! remote worker ([`super::task`]) and by cross-validation on this machine.

use crate::bail;
use crate::error::{Context, Result};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How a program run by [`run_logged`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// It exited (with a code or by a signal).
    Exited(ExitStatus),
    /// It was killed after the time limit.
    Timeout,
}

impl Exit {
    /// True for an exit with code 0.
    pub fn success(&self) -> bool {
        matches!(self, Exit::Exited(s) if s.success())
    }

    /// The exit code as text, `signal` for a program ended by a signal, or `timeout`.
    pub fn code_text(&self) -> String {
        match self {
            Exit::Exited(s) => s.code().map_or("signal".into(), |c| c.to_string()),
            Exit::Timeout => "timeout".into(),
        }
    }
}

/// Find an executable: a path (with a folder), or a name on PATH.
pub fn find_executable(name: &str) -> Option<PathBuf> {
    let p = Path::new(name);
    if p.components().count() > 1 {
        return p.is_file().then(|| p.to_path_buf());
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|c| c.is_file())
}

/// Run `argv` in `dir` with stdout and stderr to `log` (created), polling every 100 ms; killed
/// after `timeout`.
pub fn run_logged(argv: &[String], dir: &Path, log: &Path, timeout: Duration) -> Result<Exit> {
    let Some((exe, args)) = argv.split_first() else {
        bail!("a command has no program");
    };
    let out = std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
    let err = out.try_clone().context("duplicating the log file handle")?;
    let mut child = Command::new(exe)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn()
        .with_context(|| format!("starting `{}`", argv.join(" ")))?;
    let t0 = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(status)) => return Ok(Exit::Exited(status)),
            Ok(None) if t0.elapsed() > timeout => {
                let _ = child.kill();
                let _ = child.wait();
                return Ok(Exit::Timeout);
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(100)),
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(e).with_context(|| format!("waiting for `{exe}`"));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn argv(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn a_program_leaves_its_output_its_exit_code_or_a_timeout() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let log = d.join("log.txt");
        let long = Duration::from_secs(30);
        let e = run_logged(
            &argv(&["sh", "-c", "echo hi; echo oops >&2; exit 3"]),
            d,
            &log,
            long,
        )
        .unwrap();
        assert!(!e.success());
        assert_eq!(e.code_text(), "3");
        let text = std::fs::read_to_string(&log).unwrap();
        assert!(text.contains("hi") && text.contains("oops"), "{text}");
        let ok = run_logged(&argv(&["sh", "-c", "pwd"]), d, &log, long).unwrap();
        assert!(ok.success());
        let pwd = std::fs::read_to_string(&log).unwrap();
        assert_eq!(
            std::fs::canonicalize(pwd.trim()).unwrap(),
            std::fs::canonicalize(d).unwrap(),
            "runs in its folder"
        );
        let t = run_logged(&argv(&["sleep", "5"]), d, &log, Duration::from_millis(300)).unwrap();
        assert_eq!(t, Exit::Timeout);
        assert_eq!(t.code_text(), "timeout");
    }

    #[test]
    fn a_missing_program_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let e = run_logged(
            &argv(&["/nonexistent/engine", "-x"]),
            dir.path(),
            &dir.path().join("log"),
            Duration::from_secs(1),
        )
        .unwrap_err();
        assert!(format!("{e:#}").contains("/nonexistent/engine -x"), "{e:#}");
        assert!(find_executable("/nonexistent/engine").is_none());
        assert!(find_executable("sh").is_some());
    }
}
