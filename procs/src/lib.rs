//! The child processes of `multirotor_launch` and `loop_bench`, in one
//! place: [`spawn`] a program with its output in a log file, watch for the
//! first to exit ([`first_exit`], cancel-safe, for `tokio::select!`),
//! [`stop`] them (SIGINT, a grace period, then SIGKILL), read the end of a
//! log ([`Child::tail`]); the guard that refuses to open DDS outside
//! `scripts/netns` ([`require_netns`]); and the ROS arguments of the three
//! nodes ([`nodes`]).

pub mod locate;
pub mod nodes;

use std::{
    fs::File,
    io,
    path::{Path, PathBuf},
    process::{ExitCode, ExitStatus, Stdio},
    time::Duration,
};

use multirotor_ros::{sched::CpuSet, BoxError};

/// Refuse to go on outside `scripts/netns`: DDS discovery multicasts on
/// every interface, and only that namespace has loopback alone. `program`
/// and `how` (how to run it properly) go into the one line on stderr.
pub fn require_netns(program: &str, how: &str) -> Result<(), ExitCode> {
    if std::env::var("MULTIROTOR_NETNS").as_deref() == Ok("1") {
        return Ok(());
    }
    eprintln!(
        "{program}: refusing to open DDS outside scripts/netns (discovery would reach the real network); {how}"
    );
    Err(ExitCode::from(2))
}

/// The folder of the running executable, where the other binaries of the
/// build are; an error naming the first of `needed` that is not there and
/// `build_hint` (how to build it).
pub fn bin_dir(needed: &[&str], build_hint: &str) -> Result<PathBuf, BoxError> {
    let exe = std::env::current_exe()?;
    let dir = exe
        .parent()
        .ok_or("cannot find the folder of this executable")?
        .to_path_buf();
    for b in needed {
        if !dir.join(b).is_file() {
            return Err(format!(
                "{} is missing: build it first ({build_hint})",
                dir.join(b).display()
            )
            .into());
        }
    }
    Ok(dir)
}

/// A new folder for logs: `dir` if given, else `<temp>/<prefix>-<pid>`.
pub fn log_dir(dir: Option<&Path>, prefix: &str) -> Result<PathBuf, BoxError> {
    let d = match dir {
        Some(d) => d.to_path_buf(),
        None => std::env::temp_dir().join(format!("{prefix}-{}", std::process::id())),
    };
    std::fs::create_dir_all(&d).map_err(|e| format!("cannot create {}: {e}", d.display()))?;
    Ok(d)
}

/// A child process, with its name and its log (stdout and stderr).
pub struct Child {
    name: String,
    child: tokio::process::Child,
    log: PathBuf,
    /// Set once its exit was seen.
    status: Option<ExitStatus>,
}

/// Start `exe` with `args` and the extra environment `env`, stdin from
/// `/dev/null`, stdout and stderr into `log_dir/<name>.log`. Killed if the
/// [`Child`] is dropped while it runs.
pub fn spawn(
    exe: &Path,
    name: &str,
    args: &[String],
    env: &[(&str, String)],
    log_dir: &Path,
) -> Result<Child, BoxError> {
    spawn_on(exe, name, args, env, log_dir, None)
}

/// [`spawn`], restricted to the CPUs of `cpus` when given (set in the child
/// before `exec`, so all its threads inherit it).
pub fn spawn_on(
    exe: &Path,
    name: &str,
    args: &[String],
    env: &[(&str, String)],
    log_dir: &Path,
    cpus: Option<CpuSet>,
) -> Result<Child, BoxError> {
    let log = log_dir.join(format!("{name}.log"));
    let out = File::create(&log).map_err(|e| format!("cannot create {}: {e}", log.display()))?;
    let err = out.try_clone()?;
    let mut command = tokio::process::Command::new(exe);
    command
        .args(args)
        .envs(env.iter().map(|(k, v)| (*k, v.as_str())))
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .kill_on_drop(true);
    if let Some(set) = cpus {
        set.pin_child(command.as_std_mut());
    }
    let child = command
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
    Ok(Child {
        name: name.to_string(),
        child,
        log,
        status: None,
    })
}

impl Child {
    /// The name it was started with.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its process id, while it runs.
    pub fn id(&self) -> Option<u32> {
        self.child.id()
    }

    /// Its log file.
    pub fn log(&self) -> &Path {
        &self.log
    }

    /// Its exit status, once [`first_exit`] or [`stop`] saw it.
    pub fn status(&self) -> Option<ExitStatus> {
        self.status
    }

    /// The last `lines` lines of its log.
    pub fn tail(&self, lines: usize) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let all: Vec<&str> = text.lines().collect();
        all[all.len().saturating_sub(lines)..].join("\n")
    }

    /// Whether it has written nothing to its log yet: a node that hangs
    /// before its first line looks like this.
    pub fn silent(&self) -> bool {
        std::fs::metadata(&self.log).map_or(true, |m| m.len() == 0)
    }

    /// `name (pid N)`, or the name alone once it has exited.
    pub fn label(&self) -> String {
        match self.id() {
            Some(pid) => format!("{} (pid {pid})", self.name),
            None => self.name.clone(),
        }
    }

    /// Send SIGINT (what Ctrl-C sends: the nodes stop cleanly).
    pub fn interrupt(&self) {
        if let Some(pid) = self.id().and_then(|p| i32::try_from(p).ok()) {
            let _ = nix::sys::signal::kill(
                nix::unistd::Pid::from_raw(pid),
                nix::sys::signal::Signal::SIGINT,
            );
        }
    }

    /// Wait for it to exit (cancel-safe).
    pub async fn wait(&mut self) -> io::Result<ExitStatus> {
        if let Some(s) = self.status {
            return Ok(s);
        }
        let s = self.child.wait().await?;
        self.status = Some(s);
        Ok(s)
    }
}

/// The first of the `children` still running to exit: its index and exit
/// status. Cancel-safe (for `tokio::select!`); pending for ever when none
/// is running.
pub async fn first_exit(children: &mut [Child]) -> (usize, io::Result<ExitStatus>) {
    let running: Vec<_> = children
        .iter_mut()
        .enumerate()
        .filter(|(_, c)| c.status.is_none())
        .map(|(i, c)| Box::pin(async move { (i, c.wait().await) }))
        .collect();
    if running.is_empty() {
        return std::future::pending().await;
    }
    futures::future::select_all(running).await.0
}

/// Stop the `children`: SIGINT to all, then wait up to `grace` for them,
/// then SIGKILL who is left. A line per child (`name: exit status` or
/// `name: killed after ...`).
pub async fn stop(children: &mut [Child], grace: Duration) -> Vec<String> {
    for c in children.iter().filter(|c| c.status.is_none()) {
        c.interrupt();
    }
    let deadline = tokio::time::Instant::now() + grace;
    let mut lines = Vec::new();
    for c in children.iter_mut() {
        let line = match tokio::time::timeout_at(deadline, c.wait()).await {
            Ok(Ok(status)) => format!("{}: {status}", c.name),
            Ok(Err(e)) => format!("{}: cannot wait for it: {e}", c.name),
            Err(_) => {
                let _ = c.child.kill().await;
                c.status = c.child.try_wait().ok().flatten();
                format!("{}: killed after {grace:?}", c.name)
            }
        };
        lines.push(line);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sh(name: &str, script: &str, dir: &Path) -> Child {
        spawn(
            Path::new("/bin/sh"),
            name,
            &["-c".to_string(), script.to_string()],
            &[("MULTIROTOR_PROCS_TEST", "42".to_string())],
            dir,
        )
        .unwrap()
    }

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("multirotor_procs_{tag}_{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[tokio::test]
    async fn logs_first_exit_and_tail() {
        let d = dir("exit");
        let mut children = vec![
            sh("slow", "exec sleep 30", &d),
            sh(
                "quick",
                "echo one; echo two $MULTIROTOR_PROCS_TEST; exit 3",
                &d,
            ),
        ];
        let (i, status) = first_exit(&mut children).await;
        assert_eq!(i, 1);
        assert_eq!(status.unwrap().code(), Some(3));
        assert_eq!(children[1].tail(1), "two 42");
        assert_eq!(children[1].tail(5), "one\ntwo 42");
        // the exited one is not reported again: only the slow one is left
        let again =
            tokio::time::timeout(Duration::from_millis(200), first_exit(&mut children)).await;
        assert!(again.is_err(), "reported an exited child twice");
        let lines = stop(&mut children, Duration::from_secs(5)).await;
        assert!(lines[0].starts_with("slow: signal: 2"), "{lines:?}");
        assert_eq!(lines[1], "quick: exit status: 3");
        let _ = std::fs::remove_dir_all(d);
    }

    #[tokio::test]
    async fn a_child_that_has_logged_nothing_is_silent() {
        let d = dir("silent");
        let mut children = vec![
            sh("talker", "echo hello; exec sleep 30", &d),
            sh("mute", "exec sleep 30", &d),
        ];
        let t = std::time::Instant::now();
        while children[0].silent() && t.elapsed() < Duration::from_secs(10) {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        assert!(!children[0].silent(), "talker's line never reached its log");
        assert!(children[1].silent());
        let pid = children[1].id().unwrap();
        assert_eq!(children[1].label(), format!("mute (pid {pid})"));
        stop(&mut children, Duration::from_secs(5)).await;
        assert_eq!(children[1].label(), "mute");
        let _ = std::fs::remove_dir_all(d);
    }

    #[tokio::test]
    async fn a_child_that_ignores_sigint_is_killed_after_the_grace() {
        let d = dir("kill");
        let mut children = vec![sh("stubborn", "trap '' INT; exec sleep 30", &d)];
        // give the shell time to install the trap
        tokio::time::sleep(Duration::from_millis(200)).await;
        let t = std::time::Instant::now();
        let lines = stop(&mut children, Duration::from_millis(300)).await;
        assert_eq!(lines, ["stubborn: killed after 300ms"]);
        assert!(t.elapsed() < Duration::from_secs(5));
        assert!(children[0].status().is_some_and(|s| !s.success()));
        let _ = std::fs::remove_dir_all(d);
    }
}
