//! Helpers for the multi-process tests: real `ibri` daemon and camera
//! processes on real iceoryx2 shared memory, each test under its own
//! instance name so that `cargo test` runs them in parallel.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use ibri_client::{Connection, Control, Updates};
use ibri_proto::Instance;

/// The `ibri` binary: `$IBRI_BIN`, else beside this executable (the soak
/// program) or beside its `deps/` folder (the tests), where `cargo test
/// --workspace` and `cargo build` put it.
pub fn ibri_bin() -> PathBuf {
    if let Some(p) = std::env::var_os("IBRI_BIN") {
        return p.into();
    }
    let exe = std::env::current_exe().expect("own executable");
    let beside = exe.parent().map(|d| d.join("ibri"));
    let above = exe
        .parent()
        .and_then(|d| d.parent())
        .map(|d| d.join("ibri"));
    let found = [beside, above].into_iter().flatten().find(|p| p.exists());
    found.unwrap_or_else(|| {
        panic!("the ibri binary is not built: run `cargo build --workspace` (or set IBRI_BIN)")
    })
}

/// A unique instance for one test, whose shared-memory leftovers are
/// removed when it is dropped.
#[derive(Debug)]
pub struct TestInstance {
    pub instance: Instance,
}

impl TestInstance {
    pub fn new(test: &str) -> TestInstance {
        static N: AtomicUsize = AtomicUsize::new(0);
        let mut name = format!(
            "t{}-{}-{test}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        );
        name.truncate(ibri_proto::names::MAX_INSTANCE_LEN);
        TestInstance {
            instance: Instance::new(&name).expect("valid test instance name"),
        }
    }

    pub fn name(&self) -> &str {
        self.instance.as_str()
    }
}

impl Drop for TestInstance {
    fn drop(&mut self) {
        self.instance.remove_leftovers();
    }
}

/// The instance's files in `/dev/shm`.
pub fn shm_files(t: &TestInstance) -> Vec<PathBuf> {
    let prefix = t.instance.file_prefix();
    std::fs::read_dir("/dev/shm")
        .expect("/dev/shm")
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .map(|e| e.path())
        .collect()
}

/// A child process, stopped with SIGTERM (then SIGKILL) when dropped.
#[derive(Debug)]
pub struct Process {
    pub child: Child,
}

impl Process {
    pub fn spawn(args: &[&str]) -> Process {
        Process::spawn_with_env(args, &[])
    }

    /// [`Process::spawn`] with `env` added to its environment.
    pub fn spawn_with_env(args: &[&str], env: &[(&str, &str)]) -> Process {
        let child = Command::new(ibri_bin())
            .args(args)
            .envs(env.iter().copied())
            .stdin(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("spawning ibri {args:?}: {e}"));
        Process { child }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Sends a signal.
    pub fn signal(&self, signal: rustix::process::Signal) {
        if let Some(pid) = rustix::process::Pid::from_raw(self.child.id() as i32) {
            let _ = rustix::process::kill_process(pid, signal);
        }
    }

    /// Waits for the process to exit; its exit status.
    pub fn wait(&mut self, timeout: Duration) -> Option<std::process::ExitStatus> {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if let Ok(Some(s)) = self.child.try_wait() {
                return Some(s);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        None
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        self.signal(rustix::process::Signal::TERM);
        if self.wait(Duration::from_secs(5)).is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Resident memory of process `pid` in KiB (0 if it cannot be read).
pub fn rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

/// CPU time (user + system) of process `pid` in seconds (0 if unreadable).
pub fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // Fields after the parenthesised command name; utime and stime are 14 and 15.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<u64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|v| v.parse().ok())
        .collect();
    let ticks = f.iter().sum::<u64>() as f64;
    ticks / rustix::param::clock_ticks_per_second() as f64
}

/// A dev sequence folder; `None` without the development data.
pub fn sequence(name: &str) -> Option<PathBuf> {
    ibri_dataset::dev_data(&format!("sequences/{name}"))
}

/// Starts a daemon of `t` and waits until it answers.
pub fn daemon(t: &TestInstance, extra: &[&str]) -> Process {
    daemon_with_env(t, extra, &[])
}

/// [`daemon`] with `env` added to its environment.
pub fn daemon_with_env(t: &TestInstance, extra: &[&str], env: &[(&str, &str)]) -> Process {
    let mut args = vec!["daemon", "--instance", t.name()];
    args.extend_from_slice(extra);
    let p = Process::spawn_with_env(&args, env);
    wait_for_daemon(&t.instance, Duration::from_secs(20));
    p
}

/// The control ports of `instance`.
pub fn control(instance: &Instance) -> Control {
    Connection::open(instance)
        .and_then(|c| c.control())
        .expect("control ports")
}

/// A subscription to every update of `instance`.
pub fn updates(instance: &Instance) -> Updates {
    Connection::open(instance)
        .and_then(|c| c.updates())
        .expect("track subscription")
}

/// Waits until a daemon of `instance` answers a status request.
pub fn wait_for_daemon(instance: &Instance, timeout: Duration) {
    let mut client = control(instance).with_timeout(Duration::from_millis(200));
    let deadline = Instant::now() + timeout;
    while client.status().is_err() {
        assert!(
            Instant::now() < deadline,
            "daemon of {} did not answer within {timeout:?}",
            instance.as_str()
        );
    }
}

/// Writes an `ibri synth` scene of `frames` frames into `dir/name`.
pub fn synth(dir: &std::path::Path, name: &str, frames: usize, seed: u64) -> PathBuf {
    synth_sized(dir, name, frames, seed, None, false, 1.0).expect("ibri synth")
}

/// [`synth`] at a chosen frame size (width, height), in RGB or gray,
/// covering `span` of the scene's path (`ibri synth --span`), as an error on
/// failure.
pub fn synth_sized(
    dir: &std::path::Path,
    name: &str,
    frames: usize,
    seed: u64,
    size: Option<(usize, usize)>,
    rgb: bool,
    span: f64,
) -> anyhow::Result<PathBuf> {
    let seq = dir.join(name);
    let mut cmd = Command::new(ibri_bin());
    cmd.arg("synth")
        .arg(&seq)
        .args(["--frames", &frames.to_string(), "--seed", &seed.to_string()]);
    if let Some((w, h)) = size {
        cmd.args(["--width", &w.to_string(), "--height", &h.to_string()]);
    }
    if rgb {
        cmd.arg("--rgb");
    }
    cmd.args(["--span", &span.to_string()]);
    let ok = cmd
        .stdout(Stdio::null())
        .status()
        .map_err(|e| anyhow::anyhow!("running ibri synth: {e}"))?;
    anyhow::ensure!(ok.success(), "ibri synth failed for {}", seq.display());
    Ok(seq)
}

/// A camera process replaying `seq` as `name` at `fps`, starting at once.
pub fn camera(t: &TestInstance, seq: &std::path::Path, name: &str, fps: u32) -> Process {
    let fps = fps.to_string();
    Process::spawn(&[
        "camera",
        seq.to_str().unwrap(),
        "--instance",
        t.name(),
        "--name",
        name,
        "--fps",
        &fps,
        "--no-wait",
    ])
}

/// Starts a target (with `preset`, else the daemon's default) once the
/// camera process has created its stream (the start is refused with
/// `UnknownCamera` until then); panics after 20 s.
pub fn start_target(
    c: &mut Control,
    camera: &str,
    rect: ibri_proto::Rect,
    preset: Option<&str>,
    lease: Option<Duration>,
) -> ibri_proto::TargetId {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let mut start = c.start(camera, rect);
        if let Some(p) = preset {
            start = start.preset(p);
        }
        if let Some(l) = lease {
            start = start.lease(l);
        }
        match start.send() {
            Ok(id) => return id,
            Err(e) => assert!(Instant::now() < deadline, "start on {camera}: {e}"),
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}
