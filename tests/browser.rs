//! The field page in real headless Chromium, driven over WebDriver
//! (chromedriver) from this test: walls appear as the scan proceeds,
//! switching stories changes the drawing, the status numbers are the
//! daemon's, the coverage layer is the daemon's, rooms are drawn with
//! their areas, the top three suggested setups are drawn with lines from
//! the current setup, and the page recovers when the daemon restarts; on
//! a daemon beyond loopback it asks for the token and, given the control
//! token, stops and starts the scanner.
//! Saves a screenshot to target/test-artifacts/field-page.png.

mod common;

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::http::{self, Reply};
use common::path_str;
use common::process::{Client, Process};
use serde_json::{Value, json};

const CHROMIUM: &str = "/usr/bin/chromium";
const CHROMEDRIVER: &str = "/usr/bin/chromedriver";

struct Driver {
    child: Child,
    base: String,
    session: String,
    _profile: tempfile::TempDir,
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = http::request(
            &self.base,
            "DELETE",
            &format!("/session/{}", self.session),
            None,
            &[],
        );
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts chromedriver on a port of its own choosing (`--port=0`) and
/// returns it with the port it reports. A port picked here and handed over
/// could be taken by a daemon of a parallel test first; chromedriver would
/// then exit while the probe reached that daemon instead.
fn spawn_chromedriver() -> (Child, u16) {
    let mut child = Command::new(CHROMEDRIVER)
        .arg("--port=0")
        .stdout(Stdio::piped())
        .spawn()
        .expect("chromedriver starts");
    let stdout = child.stdout.take().expect("piped stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    // Reads on to the end, so chromedriver never blocks on a full pipe.
    std::thread::spawn(move || {
        for line in std::io::BufRead::lines(std::io::BufReader::new(stdout)).map_while(Result::ok) {
            if let Some(rest) = line.split("started successfully on port ").nth(1) {
                let _ = tx.send(rest.trim_end_matches('.').trim().parse::<u16>());
            }
        }
    });
    match rx.recv_timeout(Duration::from_secs(20)) {
        Ok(Ok(port)) => (child, port),
        other => {
            let _ = child.kill();
            panic!("chromedriver never said its port: {other:?}");
        }
    }
}

impl Driver {
    fn start() -> Driver {
        assert!(
            std::path::Path::new(CHROMIUM).exists() && std::path::Path::new(CHROMEDRIVER).exists(),
            "{CHROMIUM} and {CHROMEDRIVER} are needed: apt-get install chromium chromium-driver \
             (.ci/run does)"
        );
        let (child, port) = spawn_chromedriver();
        let base = format!("http://127.0.0.1:{port}");
        let profile = tempfile::tempdir().unwrap();
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": CHROMIUM,
                "args": [
                    "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                    "--disable-background-networking", "--disable-component-update",
                    "--disable-sync", "--disable-quic", "--window-size=1280,800",
                    format!("--user-data-dir={}", path_str(profile.path())),
                ]
            }
        }}});
        let r = http::post(&base, "/session", &caps);
        assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
        let session = r.json()["value"]["sessionId"].as_str().unwrap().to_string();
        Driver {
            child,
            base,
            session,
            _profile: profile,
        }
    }

    fn call(&self, path: &str, body: Value) -> Reply {
        let r = http::post(
            &self.base,
            &format!("/session/{}{path}", self.session),
            &body,
        );
        assert_eq!(
            r.status,
            200,
            "{path}: {}",
            String::from_utf8_lossy(&r.body)
        );
        r
    }

    fn open(&self, url: &str) {
        self.call("/url", json!({ "url": url }));
    }

    /// Runs JavaScript in the page; returns its value.
    fn js(&self, script: &str) -> Value {
        self.call("/execute/sync", json!({ "script": script, "args": [] }))
            .json()["value"]
            .clone()
    }

    /// Waits (bounded) until `script` returns something truthy.
    fn wait_for(&self, script: &str, what: &str, limit: Duration) -> Value {
        let start = Instant::now();
        loop {
            let v = self.js(script);
            if !(v.is_null() || v == false || v == 0 || v == "") {
                return v;
            }
            assert!(start.elapsed() < limit, "{what}: not within {limit:?}");
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn screenshot(&self, name: &str) {
        let r = http::get(&self.base, &format!("/session/{}/screenshot", self.session));
        let b64 = r.json()["value"].as_str().unwrap().to_string();
        let dir = common::repo().join("target/test-artifacts");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(name), decode_base64(&b64)).unwrap();
    }
}

fn decode_base64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let bytes: Vec<u8> = s
        .bytes()
        .filter(|c| *c != b'=' && !c.is_ascii_whitespace())
        .collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for chunk in bytes.chunks(4) {
        let v: Vec<u32> = chunk.iter().map(|&c| val(c) as u32).collect();
        let n = v.iter().fold(0u32, |a, x| a << 6 | x) << (6 * (4 - v.len()));
        out.extend_from_slice(&n.to_be_bytes()[1..v.len()]);
    }
    out
}

fn number(v: &Value) -> u64 {
    v.as_str()
        .unwrap_or("")
        .replace(',', "")
        .parse()
        .unwrap_or(0)
}

/// The daemon's suggestions, once made (bounded wait).
fn wait_for_suggestions(page: &str) -> Vec<Value> {
    let start = Instant::now();
    loop {
        let s = http::get(page, "/api/suggest").json();
        if s["pending"] == false {
            return s["suggestions"].as_array().unwrap().clone();
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "no suggestions: {s}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

#[test]
fn the_field_page_follows_the_scan_and_survives_a_restart() {
    // The browser first: started under a loaded machine's suite it can
    // take seconds, and the page must see the scan from its start.
    let browser = Driver::start();
    let (_scanner, at) =
        Process::fake_scanner("a_office", &["--points", "300000", "--rate", "80000"]);
    let state = tempfile::tempdir().unwrap();
    let dir = path_str(state.path()).to_string();
    let (mut daemon, address) = Process::serve(&at, &["--state-dir", &dir]);
    let page = daemon.page.clone().unwrap();
    // The restarted daemon comes back on the port this one was given.
    let http_at = page
        .trim_start_matches("http://")
        .trim_end_matches('/')
        .to_string();
    browser.open(&page);
    browser.wait_for(
        "return document.getElementById('link').textContent === 'live'",
        "connected",
        Duration::from_secs(20),
    );

    // Walls appear while the scan runs: fewer early than at the end.
    let early = browser.wait_for(
        "return document.querySelectorAll('#walls line').length",
        "first walls",
        Duration::from_secs(60),
    );
    let mut client = Client::connect(&address);
    let plan = client.complete_plan();
    browser.wait_for(
        "return document.getElementById('version').textContent.includes('complete')",
        "the complete plan on the page",
        Duration::from_secs(20),
    );
    let story0 = browser.js("return Array.from(document.querySelectorAll('#walls line')).map(l => l.dataset.wallId).join(',')");
    let late = story0.as_str().unwrap().split(',').count() as u64;
    assert!(
        late > early.as_u64().unwrap(),
        "walls grew: {early} then {late}"
    );
    let expected0 = plan["plan"]["walls"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|w| w["stories"].as_array().unwrap().contains(&json!(0)))
        .count() as u64;
    assert_eq!(late, expected0, "the page draws story 0's walls");
    // Where the rooms take walls on past their fitted ends: drawn apart.
    let inferred0: usize = plan["plan"]["walls"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|w| {
            let at = |p: &Value| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()];
            let (start, end) = (at(&w["start"]), at(&w["end"]));
            w["reach"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|r| r["story"] == 0)
                .flat_map(move |r| [(at(&r["start"]), start), (end, at(&r["end"]))])
                .collect::<Vec<_>>()
        })
        .filter(|(a, b)| (b[0] - a[0]).hypot(b[1] - a[1]) > 0.05)
        .count();
    assert!(inferred0 > 0, "the office's partitions run on to its walls");
    assert_eq!(
        browser.js("return document.querySelectorAll('#inferred line').length"),
        json!(inferred0)
    );

    // The status numbers are the daemon's.
    let status = client.final_status(&plan);
    let stored = browser.wait_for(
        &format!("return document.getElementById('stored').textContent.replace(/,/g, '') === '{}' && document.getElementById('stored').textContent", status["points_stored"]),
        "stored count",
        Duration::from_secs(10),
    );
    assert_eq!(number(&stored), status["points_stored"].as_u64().unwrap());
    let received = browser.js("return document.getElementById('received').textContent");
    assert_eq!(
        number(&received),
        status["points_received"].as_u64().unwrap()
    );
    // A status may carry the final counts while the link still says
    // scanning; the scanner's end comes in a status soon after.
    let scanner = browser.wait_for(
        "const s = document.getElementById('scanner').textContent; return s === 'finished' && s",
        "scanner finished",
        Duration::from_secs(10),
    );
    assert_eq!(scanner, "finished");

    // Another story, another drawing.
    let last = plan["plan"]["stories"].as_array().unwrap().last().unwrap()["index"]
        .as_u64()
        .unwrap();
    assert!(last > 0, "the office has several stories");
    browser.js(&format!(
        "document.querySelector('#stories [data-story=\"{last}\"]').click()"
    ));
    let other = browser.js("return Array.from(document.querySelectorAll('#walls line')).map(l => l.dataset.wallId).join(',')");
    assert_eq!(
        browser.js("return document.getElementById('plan').dataset.story"),
        last.to_string()
    );
    assert_ne!(other, story0, "story {last} draws other walls");
    browser.js("document.querySelector('#stories [data-story=\"0\"]').click()");

    // The coverage layer draws the daemon's cells of the story shown, and
    // the button hides it.
    let coverage = http::get(&page, "/api/coverage").json();
    let seen = |k: usize| {
        coverage["stories"][k]["counts"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|n| n.as_u64() > Some(0))
            .count() as u64
    };
    assert!(seen(0) > 100, "the scan reached into story 0");
    let drawn = "Number(document.getElementById('coverage').dataset.cells)";
    let cells = &format!("return {drawn}");
    browser.wait_for(
        &format!("return {drawn} === {}", seen(0)),
        "story 0's coverage",
        Duration::from_secs(10),
    );
    browser.js("document.getElementById('show-coverage').click()");
    assert_eq!(browser.js(cells), 0, "hidden");
    browser.js("document.getElementById('show-coverage').click()");
    assert_eq!(browser.js(cells).as_u64(), Some(seen(0)));

    // Story 0's rooms are filled, each labelled with its area, and the
    // button hides them.
    let rooms0: Vec<&Value> = plan["plan"]["rooms"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["story"] == 0)
        .collect();
    assert!(!rooms0.is_empty(), "the office's ground story has rooms");
    let drawn = browser.wait_for(
        &format!(
            "const p = document.querySelectorAll('#rooms polygon'); \
             return p.length === {} && Array.from(p).map(e => Number(e.dataset.area))",
            rooms0.len()
        ),
        "story 0's rooms",
        Duration::from_secs(10),
    );
    let areas: Vec<f64> = rooms0.iter().map(|r| r["area"].as_f64().unwrap()).collect();
    let drawn: Vec<f64> = drawn
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_f64().unwrap())
        .collect();
    assert_eq!(drawn, areas);
    let labels = browser.js(
        "return Array.from(document.querySelectorAll('#room-labels text')).map(t => t.textContent)",
    );
    let expected: Vec<String> = areas.iter().map(|a| format!("{a:.1} m²")).collect();
    assert_eq!(labels, json!(expected));
    let shown = "return document.querySelectorAll('#rooms polygon, #room-labels text').length";
    browser.js("document.getElementById('show-rooms').click()");
    assert_eq!(browser.js(shown), 0, "hidden");
    browser.js("document.getElementById('show-rooms').click()");
    assert_eq!(browser.js(shown).as_u64(), Some(2 * areas.len() as u64));

    // The top three suggested setups are drawn where the daemon puts them,
    // each with a line from the current setup and a line in the list.
    let suggested = wait_for_suggestions(&page);
    let top: Vec<&Value> = suggested.iter().take(3).collect();
    assert!(!top.is_empty(), "the finished scan has suggestions");
    let marks = browser.wait_for(
        &format!(
            "const m = document.querySelectorAll('#suggested-marks circle'); \
             return m.length === {} && Array.from(m).map(c => [Number(c.dataset.x), Number(c.dataset.y)])",
            top.len()
        ),
        "the suggested setups on the page",
        Duration::from_secs(20),
    );
    for (mark, s) in marks.as_array().unwrap().iter().zip(&top) {
        for k in 0..2 {
            let (drawn, given) = (
                mark[k].as_f64().unwrap(),
                s["position"][k].as_f64().unwrap(),
            );
            assert!(
                (drawn - given).abs() < 1e-6,
                "drawn at {mark}, suggested {s}"
            );
        }
    }
    let current = plan["plan"]["setups"].as_array().unwrap().last().unwrap()["position"].clone();
    let lines = browser.js(
        "return Array.from(document.querySelectorAll('#suggested line')).map(l => [Number(l.getAttribute('x1')), Number(l.getAttribute('y1'))])",
    );
    assert_eq!(lines.as_array().unwrap().len(), top.len());
    for from in lines.as_array().unwrap() {
        for k in 0..2 {
            assert!((from[k].as_f64().unwrap() - current[k].as_f64().unwrap()).abs() < 1e-6);
        }
    }
    let listed = browser.js(
        "return Array.from(document.querySelectorAll('#suggestions li')).map(l => l.textContent)",
    );
    for (line, s) in listed.as_array().unwrap().iter().zip(&top) {
        let line = line.as_str().unwrap();
        assert!(
            line.starts_with(&format!("+{} walls", s["expected"]["walls"]))
                && line.ends_with(s["reason"].as_str().unwrap()),
            "the list says what {s} expects: {line}"
        );
    }
    assert_eq!(
        browser.js("return document.querySelectorAll('#suggested-marks text').length"),
        json!(2 * top.len())
    );
    browser.screenshot("field-page.png");

    // The daemon goes away: the page says so; it comes back: the page
    // reconnects by itself and shows the plan again.
    daemon.kill();
    browser.wait_for(
        "return document.getElementById('banner').classList.contains('show')",
        "the banner",
        Duration::from_secs(15),
    );
    let (_daemon, _) = Process::serve_with_http(&at, &http_at, &["--state-dir", &dir]);
    browser.wait_for(
        "return document.getElementById('link').textContent === 'live'",
        "reconnected",
        Duration::from_secs(30),
    );
    browser.wait_for(
        "return document.querySelectorAll('#walls line').length > 0 && !document.getElementById('banner').classList.contains('show')",
        "the plan after the restart",
        Duration::from_secs(30),
    );
}

#[test]
fn beyond_loopback_the_page_asks_for_the_token_and_the_control_token_controls() {
    let (_scanner, at) =
        Process::fake_scanner("a_office", &["--points", "300000", "--rate", "40000"]);
    let state = tempfile::tempdir().unwrap();
    let (_daemon, at) = Process::serve_on(
        &at,
        "127.0.0.1:0",
        "0.0.0.0:0",
        &["--state-dir", path_str(state.path())],
        &["page on ", "watch token in ", "control token in "],
    );
    let page = at[0].replace("0.0.0.0", "127.0.0.1");
    let token = |path: &str| std::fs::read_to_string(path).unwrap().trim().to_string();
    let (watch, control) = (&token(&at[1]), &token(&at[2]));
    let browser = Driver::start();
    browser.open(&page);
    browser.wait_for(
        "return document.getElementById('login').classList.contains('show')",
        "the token form",
        Duration::from_secs(20),
    );
    let submit = |token: &str| {
        browser.js(&format!(
            "document.getElementById('token').value = '{token}'; \
             document.querySelector('#login button').click()"
        ));
    };
    submit("a-wrong-token");
    browser.wait_for(
        "return document.getElementById('login-why').textContent.includes('refused')",
        "a wrong token refused",
        Duration::from_secs(20),
    );
    // A watch token watches, without the scanner's buttons.
    submit(watch);
    browser.wait_for(
        "return document.querySelectorAll('#walls line').length > 0",
        "walls with the watch token",
        Duration::from_secs(60),
    );
    assert_eq!(
        browser.js("return document.getElementById('controls').hidden"),
        true
    );
    // The control token, kept by the browser across a reload.
    browser.js(&format!(
        "localStorage.setItem('fenestra-token', '{control}')"
    ));
    browser.open(&page);
    browser.wait_for(
        "return !document.getElementById('controls').hidden && document.getElementById('link').textContent === 'live'",
        "the scanner's buttons",
        Duration::from_secs(20),
    );
    browser.js("document.getElementById('scan-stop').click()");
    browser.wait_for(
        "return document.getElementById('scanner').textContent === 'stopped' && !document.getElementById('scan-start').disabled",
        "stopped from the page",
        Duration::from_secs(20),
    );
    browser.js("document.getElementById('scan-start').click()");
    browser.wait_for(
        "return document.getElementById('scanner').textContent === 'finished'",
        "the scan finished after starting again",
        Duration::from_secs(120),
    );
}
