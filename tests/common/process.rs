//! Real `fenestra` processes for tests, and a client of the daemon's
//! protocol over a real socket. Everything bounded: processes are killed
//! when dropped, reads time out.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use serde_json::Value;

/// A `fenestra` child process, killed when dropped.
pub struct Process {
    pub child: Child,
    /// Its stdout, line by line (read on a thread, so waits are bounded).
    pub lines: Receiver<String>,
    /// `fenestra serve`'s page and HTTP API, `http://127.0.0.1:PORT/`.
    pub page: Option<String>,
}

/// No test waits longer than this for a process to announce itself.
const ANNOUNCE_TIMEOUT: Duration = Duration::from_secs(60);

impl Process {
    /// Starts `fenestra ARGS` and waits for a stdout line starting with
    /// each of `announces`, in order; returns what follows each.
    pub fn start(args: &[&str], announces: &[&str]) -> (Process, Vec<String>) {
        Process::start_with_env(args, &[], announces)
    }

    /// `start` with environment variables set for the process.
    pub fn start_with_env(
        args: &[&str],
        env: &[(&str, &str)],
        announces: &[&str],
    ) -> (Process, Vec<String>) {
        let mut child = Command::new(env!("CARGO_BIN_EXE_fenestra"))
            .args(args)
            .envs(env.iter().copied())
            .stdout(Stdio::piped())
            .spawn()
            .expect("fenestra starts");
        let stdout = BufReader::new(child.stdout.take().expect("stdout"));
        let (tx, lines) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in stdout.lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    return;
                }
            }
        });
        let mut found = Vec::new();
        for announce in announces {
            loop {
                let line = lines
                    .recv_timeout(ANNOUNCE_TIMEOUT)
                    .unwrap_or_else(|e| panic!("fenestra {args:?} did not say {announce:?}: {e}"));
                if let Some(rest) = line.trim().strip_prefix(announce) {
                    found.push(rest.to_string());
                    break;
                }
            }
        }
        let page = None;
        (Process { child, lines, page }, found)
    }

    /// The fake scanner on a building, on 127.0.0.1:0; returns its address.
    pub fn fake_scanner(building: &str, extra: &[&str]) -> (Process, String) {
        let path = super::fixture(&format!("buildings/{building}.toml"));
        let mut args = vec!["fake-scanner", "--building", super::path_str(&path)];
        args.extend_from_slice(extra);
        let (p, mut at) = Process::start(&args, &["listening on "]);
        (p, at.remove(0))
    }

    /// `fenestra serve` on 127.0.0.1:0 (client protocol and HTTP);
    /// returns its client address. The page's is in `page`.
    pub fn serve(scanner: &str, extra: &[&str]) -> (Process, String) {
        Process::serve_with_http(scanner, "127.0.0.1:0", extra)
    }

    /// `fenestra serve` with its page on `http` (to restart on the same).
    pub fn serve_with_http(scanner: &str, http: &str, extra: &[&str]) -> (Process, String) {
        let announces = ["client protocol on ", "page on "];
        let (mut p, mut at) = Process::serve_on(scanner, "127.0.0.1:0", http, extra, &announces);
        p.page = Some(at.remove(1));
        (p, at.remove(0))
    }

    /// `fenestra serve` against the scanner at `scanner` (HOST:PORT, or
    /// a whole address: `serial://`, `dir://`), the
    /// client protocol on `listen` and the page on `http`, waiting for
    /// each of `announces` (as [`Process::start`]).
    pub fn serve_on(
        scanner: &str,
        listen: &str,
        http: &str,
        extra: &[&str],
        announces: &[&str],
    ) -> (Process, Vec<String>) {
        // HOST:PORT is TCP; any other address is given whole.
        let scanner = match scanner.contains("://") {
            true => scanner.to_string(),
            false => format!("tcp://{scanner}"),
        };
        let mut args = vec!["serve", "--scanner", &scanner, "--listen", listen];
        args.extend_from_slice(&["--http", http]);
        args.extend_from_slice(extra);
        Process::start(&args, announces)
    }

    /// SIGKILL: no chance to flush or clean up.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        self.kill();
    }
}

/// A TCP connection to `address` with a receive buffer of about `bytes`,
/// set before connecting (the window is agreed then): a slow link.
pub fn stream_with_window(address: &str, bytes: usize) -> TcpStream {
    use nix::sys::socket::{
        AddressFamily, SockFlag, SockType, SockaddrIn, connect, setsockopt, socket, sockopt,
    };
    let addr: std::net::SocketAddrV4 = address.parse().expect("an IPv4 address");
    let fd = socket(
        AddressFamily::Inet,
        SockType::Stream,
        SockFlag::empty(),
        None,
    )
    .unwrap();
    setsockopt(&fd, sockopt::RcvBuf, &bytes).unwrap();
    connect(
        std::os::fd::AsRawFd::as_raw_fd(&fd),
        &SockaddrIn::from(addr),
    )
    .unwrap();
    TcpStream::from(fd)
}

/// A client of the daemon: NDJSON over TCP.
pub struct Client {
    reader: BufReader<TcpStream>,
    writer: TcpStream,
}

/// No test waits longer than this for one message.
const READ_TIMEOUT: Duration = Duration::from_secs(60);

impl Client {
    pub fn connect(address: &str) -> Client {
        Client::from(TcpStream::connect(address).expect("daemon accepts"))
    }

    /// With a receive buffer of about `bytes`, set before connecting (the
    /// window is agreed then): a client on a slow link. It reads from the
    /// socket half a kilobyte at a time (see `next_slowly`).
    pub fn connect_with_window(address: &str, bytes: usize) -> Client {
        Client::with_buffer(stream_with_window(address, bytes), 512)
    }

    fn from(stream: TcpStream) -> Client {
        Client::with_buffer(stream, 8192)
    }

    fn with_buffer(stream: TcpStream, capacity: usize) -> Client {
        stream.set_read_timeout(Some(READ_TIMEOUT)).unwrap();
        Client {
            writer: stream.try_clone().unwrap(),
            reader: BufReader::with_capacity(capacity, stream),
        }
    }

    pub fn send(&mut self, command: &str) {
        self.writer.write_all(command.as_bytes()).unwrap();
        self.writer.write_all(b"\n").unwrap();
    }

    /// The next message, `None` when the daemon closed the connection.
    pub fn next(&mut self) -> Option<Value> {
        let mut line = String::new();
        let n = self.reader.read_line(&mut line).expect("a message in time");
        (n > 0).then(|| serde_json::from_str(&line).expect("each line is JSON"))
    }

    /// The next message, read as a slow link delivers it: a buffer's worth
    /// (see `connect_with_window`) every `pause`, whatever the messages
    /// are. (One message every so often would not be slow and steady: the
    /// kernel's buffers hold dozens of small ones, and the socket would go
    /// unread for seconds while the reader worked through them.)
    pub fn next_slowly(&mut self, pause: Duration) -> Option<Value> {
        let mut line = Vec::new();
        loop {
            if self.reader.buffer().is_empty() {
                std::thread::sleep(pause);
            }
            let available = self.reader.fill_buf().expect("a message in time");
            if available.is_empty() {
                return None;
            }
            let (taken, end) = match available.iter().position(|&b| b == b'\n') {
                Some(k) => (k + 1, true),
                None => (available.len(), false),
            };
            line.extend_from_slice(&available[..taken]);
            self.reader.consume(taken);
            if end {
                return Some(serde_json::from_slice(&line).expect("each line is JSON"));
            }
        }
    }

    /// Whether the daemon closes the connection within `limit` (reading,
    /// and throwing away, what it sent: its last line may be cut short).
    pub fn closed_within(&mut self, limit: Duration) -> bool {
        closed_within(&mut self.reader, limit)
    }

    /// The next message of `class` matching `accept`, skipping others;
    /// gives up after `limit`.
    pub fn until(
        &mut self,
        class: &str,
        limit: Duration,
        accept: impl Fn(&Value) -> bool,
    ) -> Value {
        let start = Instant::now();
        while start.elapsed() < limit {
            let msg = self.next().expect("the daemon keeps the connection");
            if msg["class"] == class && accept(&msg) {
                return msg;
            }
        }
        panic!("no {class} message as wanted within {limit:?}");
    }

    /// The STATUS that knows `plan` (a complete PLAN): the scan finished and
    /// the counters final.
    pub fn final_status(&mut self, plan: &Value) -> Value {
        let version = plan["version"].as_u64();
        self.until("STATUS", Duration::from_secs(10), |s| {
            s["scanner"] == "finished" && s["plan_version"].as_u64() >= version
        })
    }

    /// Subscribes and waits for the plan of the finished scan.
    pub fn complete_plan(&mut self) -> Value {
        self.send("?WATCH={\"plan\":true,\"status\":true};");
        self.until("PLAN", Duration::from_secs(240), |m| m["complete"] == true)
    }
}

/// Whether the other end closes `reader` within `limit`, reading (and
/// throwing away) what it sends; its reads must time out by themselves.
pub fn closed_within(reader: &mut impl std::io::Read, limit: Duration) -> bool {
    let start = Instant::now();
    let mut buf = [0u8; 65536];
    while start.elapsed() < limit {
        match reader.read(&mut buf) {
            Ok(0) => return true,
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => return true,
            Err(_) => return false,
        }
    }
    false
}
