//! `fenestra bench io`: reading throughput per format on a generated scan,
//! in MB/s and points/s. Run it from a release build.

mod accuracy;
mod external;
mod ingest;
mod suggest;

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, Subcommand};
use fenestra::building::Building;
use fenestra::cloud::{Point, Pose, Scan, Setup, SetupPoints};
use fenestra::fit::{self, FitInput, Method};
use fenestra::io::{self, Format};
use fenestra::simulate::Simulation;

use super::{Failure, Global};

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Read throughput of PTX, PTS, PLY, PCD, LAS, LAZ and E57.
    Io(IoArgs),
    /// Simulator rays per second on one core.
    Raycast(RaycastArgs),
    /// Scanner stream decoding: points per second on one core.
    Decode {
        /// Points to encode and decode.
        #[arg(long, default_value_t = 20_000_000)]
        points: usize,
    },
    /// Fake scanner to scanner link over loopback TCP, at full speed.
    Link {
        #[arg(long, default_value_t = 10_000_000)]
        points: usize,
    },
    /// The daemon end to end: ingest rate, plan latency, memory per point.
    Ingest(ingest::IngestArgs),
    /// Every building model clean and with realism: recall, precision,
    /// walls per face, floors, openings (the README's accuracy table).
    Accuracy(accuracy::AccuracyArgs),
    /// What the suggested next setup adds, against random positions and
    /// the rule of thumb, on every building model (the README's table).
    Suggest(suggest::SuggestBenchArgs),
    /// Fitting time and peak memory at the paper's scales, both methods.
    Fit(FitBenchArgs),
    /// One fit in this process (run by `bench fit` for its memory figure).
    #[command(hide = true)]
    FitOne {
        file: PathBuf,
        #[arg(long, value_enum)]
        method: Method,
    },
}

#[derive(Args)]
pub struct FitBenchArgs {
    /// Points per scan: the paper's B, A, C and four times C by default.
    #[arg(long, value_delimiter = ',', default_values_t = [77_333usize, 630_550, 2_475_973, 10_000_000])]
    sizes: Vec<usize>,
    /// The paper's method is skipped above this many points (it is slow).
    #[arg(long, default_value_t = 20_000_000)]
    paper_max: usize,
    /// Where the simulated scans go (a temporary folder otherwise).
    #[arg(long)]
    dir: Option<PathBuf>,
}

/// Peak and current resident memory of this process, MB (Linux).
fn memory_mb() -> (f64, f64) {
    let mb = |name| status_kb("self", name).map_or(f64::NAN, |kb| kb as f64 / 1024.0);
    (mb("VmHWM:"), mb("VmRSS:"))
}

/// A field of `/proc/PID/status` in kB (`pid`: a number or "self").
fn status_kb(pid: &str, name: &str) -> Option<u64> {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()?
        .lines()
        .find_map(|l| l.strip_prefix(name))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

fn decode_bench(points: usize) {
    use fenestra::scanner::{Decoder, Frame, FramePoint, Message, Station, frame::MAX_POINTS};
    let mut bytes = Vec::new();
    let mut seq = 0;
    let mut left = points;
    while left > 0 {
        let n = left.min(MAX_POINTS);
        let pts = (0..n)
            .map(|i| FramePoint {
                hz: (seq as f64 * 0.001 + i as f64 * 1e-6) % 6.2,
                v: 0.5 + (i as f64) * 2e-4,
                distance: Some(3.0 + (i % 1000) as f64 * 0.01),
                intensity: 0.5,
            })
            .collect();
        Frame {
            setup: 0,
            seq,
            timestamp_us: u64::from(seq),
            points: pts,
        }
        .encode(&mut bytes);
        seq += 1;
        left -= n;
    }
    let station = Station {
        e0: 500_000.0,
        n0: 5_000_000.0,
        h0: 300.0,
        hi: 1.6,
        orientation: 0.3,
    };
    for project in [false, true] {
        let mut buf = bytes::BytesMut::from(&bytes[..]);
        let mut decoder = Decoder::new();
        let start = Instant::now();
        let (mut count, mut sum) = (0usize, 0.0);
        while let Some(m) = decoder.next(&mut buf) {
            if let Message::Frame(f) = m {
                count += f.points.len();
                for p in &f.points {
                    if project {
                        if let Some(q) = station.point(p) {
                            sum += q[2];
                        }
                    } else {
                        sum += p.v;
                    }
                }
            }
        }
        let s = start.elapsed().as_secs_f64();
        println!(
            "{}: {count} points, {:.1} MB in {s:.3} s: {:.1} Mpoints/s, {:.0} MB/s (checksum {sum:.0})",
            if project {
                "decode + project"
            } else {
                "decode"
            },
            bytes.len() as f64 / 1e6,
            count as f64 / s / 1e6,
            bytes.len() as f64 / s / 1e6
        );
    }
}

fn link_bench(points: usize) -> Result<(), Failure> {
    use fenestra::scanner::fake::{FakeConfig, FakeScanner, FakeSetup};
    use fenestra::scanner::frame::MAX_POINTS;
    use fenestra::scanner::link::{self, LinkConfig, LinkCounters};
    use fenestra::scanner::{FramePoint, Station};
    let station = Station {
        e0: 500_000.0,
        n0: 5_000_000.0,
        h0: 300.0,
        hi: 1.6,
        orientation: 0.0,
    };
    let pts = (0..points)
        .map(|k| FramePoint {
            hz: 6.0 * k as f64 / points as f64,
            v: 0.4 + 1.2 * ((k % 997) as f64 / 997.0),
            distance: Some(3.0 + (k % 113) as f64 * 0.1),
            intensity: 0.5,
        })
        .collect();
    let setups = vec![FakeSetup {
        id: 0,
        station,
        points: pts,
    }];
    let config = FakeConfig {
        points_per_frame: MAX_POINTS,
        ..FakeConfig::default()
    };
    let runtime = tokio::runtime::Runtime::new().map_err(Failure::runtime)?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.map_err(Failure::runtime)?;
        let address = listener.local_addr().map_err(Failure::runtime)?.to_string();
        tokio::spawn(FakeScanner::new(setups, config).serve(listener));
        let (tx, mut rx) = tokio::sync::mpsc::channel(64);
        let counters = std::sync::Arc::new(LinkCounters::default());
        let start = Instant::now();
        let link = tokio::spawn(link::run(LinkConfig::new(address), tx, counters.clone()));
        let mut got = 0usize;
        while let Some(b) = rx.recv().await {
            got += b.points.len();
        }
        let seconds = start.elapsed().as_secs_f64();
        link.await.map_err(Failure::runtime)?.map_err(Failure::runtime)?;
        println!(
            "{got} points over loopback TCP in {seconds:.3} s: {:.2} Mpoints/s ({:.0} MB/s on the wire)",
            got as f64 / seconds / 1e6,
            counters.bytes.load(std::sync::atomic::Ordering::Relaxed) as f64 / seconds / 1e6
        );
        Ok(())
    })
}

fn fit_one(file: PathBuf, method: Method) -> Result<(), Failure> {
    let (scan, _) = io::read_scan(&file, None)?;
    let mut input = FitInput::default();
    input.push_scan(&scan);
    drop(scan);
    let (_, loaded) = memory_mb();
    let start = Instant::now();
    let plan = fit::fit_owned(input, method);
    let seconds = start.elapsed().as_secs_f64();
    let (peak, _) = memory_mb();
    println!(
        "{seconds} {peak} {loaded} {} {}",
        plan.stories.len(),
        plan.walls.len()
    );
    Ok(())
}

fn fit_bench(args: FitBenchArgs) -> Result<(), Failure> {
    let dir = match &args.dir {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("fenestra-bench-fit-{}", std::process::id())),
    };
    std::fs::create_dir_all(&dir).map_err(Failure::runtime)?;
    let exe = std::env::current_exe().map_err(Failure::runtime)?;
    let fixtures = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/buildings");
    println!(
        "{:<14} {:>10} {:<8} {:>9} {:>10} {:>10} {:>8} {:>6}",
        "building", "points", "method", "seconds", "loaded MB", "peak MB", "stories", "walls"
    );
    for &size in &args.sizes {
        let name = if size <= 200_000 {
            "b_hallway"
        } else if size <= 1_000_000 {
            "a_office"
        } else {
            "c_four_sides"
        };
        let building =
            Building::load(&fixtures.join(format!("{name}.toml"))).map_err(|e| Failure {
                error: e.into(),
                code: 2,
            })?;
        let mut sim = Simulation::new(building, 1);
        sim.aim_for_points(size);
        let scan = fenestra::simulate::to_scan(&sim.run());
        let path = dir.join(format!("{name}-{size}.e57"));
        io::write_scan(&path, Some(Format::E57), &scan)?;
        let points = scan.point_count();
        drop(scan);
        for method in [Method::Default, Method::Paper] {
            if method == Method::Paper && points > args.paper_max {
                println!("{name:<14} {points:>10} {:<8} {:>9}", "paper", "skipped");
                continue;
            }
            let m = if method == Method::Paper {
                "paper"
            } else {
                "default"
            };
            let out = std::process::Command::new(&exe)
                .args(["bench", "fit-one", "--method", m])
                .arg(&path)
                .output()
                .map_err(Failure::runtime)?;
            let text = String::from_utf8_lossy(&out.stdout);
            let v: Vec<&str> = text.split_whitespace().collect();
            if !out.status.success() || v.len() < 5 {
                return Err(Failure::runtime(anyhow::anyhow!(
                    "bench fit-one failed: {}",
                    String::from_utf8_lossy(&out.stderr)
                )));
            }
            let num = |i: usize| v[i].parse::<f64>().unwrap_or(f64::NAN);
            println!(
                "{name:<14} {points:>10} {m:<8} {:>9.3} {:>10.0} {:>10.0} {:>8} {:>6}",
                num(0),
                num(2),
                num(1),
                v[3],
                v[4]
            );
        }
    }
    if args.dir.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    Ok(())
}

#[derive(Args)]
pub struct RaycastArgs {
    /// Building to scan (the three-story office by default).
    #[arg(long, default_value = "fixtures/buildings/a_office.toml")]
    building: PathBuf,
    /// Angular step scale (smaller: more rays).
    #[arg(long, default_value_t = 1.0)]
    step_scale: f64,
}

fn raycast(args: RaycastArgs) -> Result<(), Failure> {
    let building = Building::load(&args.building).map_err(|e| Failure {
        error: e.into(),
        code: 2,
    })?;
    let mut sim = Simulation::new(building, 1);
    sim.set_step_scale(args.step_scale);
    println!(
        "{}: {} primitives, {} surfaces",
        args.building.display(),
        sim.geometry.primitives.len(),
        sim.geometry.surfaces.len()
    );
    for setup in sim.setups() {
        // Closest-hit queries alone, then whole columns (noise, outliers,
        // intensity), both on this one thread.
        let start = Instant::now();
        let mut hits = 0usize;
        for c in 0..setup.columns {
            for r in 0..setup.rows {
                let d = setup.true_pose.rotation * nalgebra::Vector3::from(setup.direction(c, r));
                hits += usize::from(sim.cast(setup.config.position, [d.x, d.y, d.z]).is_some());
            }
        }
        let cast = start.elapsed().as_secs_f64();
        let start = Instant::now();
        let returns: usize = (0..setup.columns)
            .map(|c| sim.column(&setup, c).iter().flatten().count())
            .sum();
        let full = start.elapsed().as_secs_f64();
        let rays = setup.cells() as f64;
        println!(
            "setup {}: {} rays, {hits} hit, {returns} returns; cast {:.2} Mrays/s, simulate {:.2} Mrays/s (one core)",
            setup.index,
            setup.cells(),
            rays / cast / 1e6,
            rays / full / 1e6
        );
    }
    Ok(())
}

#[derive(Args)]
pub struct IoArgs {
    /// Points in the generated scan (two setups).
    #[arg(long, default_value_t = 2_000_000)]
    points: usize,
    /// Timed reads per format; the best is reported.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Where to write the generated files (a temporary folder otherwise).
    #[arg(long)]
    dir: Option<PathBuf>,
}

/// A deterministic scan of room-like surfaces seen from two setups.
fn synthetic_scan(points: usize) -> Scan {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let setups = [
        Pose::from_heading(0.3, [500_012.5, 5_000_020.0, 301.6]),
        Pose::from_heading(-1.1, [500_030.0, 5_000_004.0, 301.4]),
    ];
    let mut scan = Scan::default();
    for (id, pose) in setups.iter().enumerate() {
        let n = points / 2;
        let pts = (0..n)
            .map(|_| {
                let (u, v, w) = (next(), next(), next());
                let wall = (w * 4.0) as u32;
                let local = match wall {
                    0 => [8.0 + 0.003 * v, 20.0 * u - 10.0, 6.0 * v],
                    1 => [20.0 * u, 9.5, 6.0 * v],
                    2 => [20.0 * u, -7.0, 6.0 * v],
                    _ => [20.0 * u, 16.5 * v - 7.0, 3.1],
                };
                let [x, y, z] = pose.apply(local);
                Point {
                    x,
                    y,
                    z,
                    intensity: Some((0.2 + 0.6 * w) as f32),
                    rgb: None,
                }
            })
            .collect();
        scan.setups.push(SetupPoints {
            setup: Setup::new(id as u32, *pose),
            points: pts,
        });
    }
    scan
}

pub fn run(global: &Global, cmd: BenchCommand) -> Result<(), Failure> {
    let args = match cmd {
        BenchCommand::Io(args) => args,
        BenchCommand::Raycast(args) => return raycast(args),
        BenchCommand::Fit(args) => return fit_bench(args),
        BenchCommand::Ingest(args) => return ingest::run(args),
        BenchCommand::Accuracy(args) => return accuracy::run(args),
        BenchCommand::Suggest(args) => return suggest::run(args),
        BenchCommand::Link { points } => return link_bench(points),
        BenchCommand::Decode { points } => {
            decode_bench(points);
            return Ok(());
        }
        BenchCommand::FitOne { file, method } => return fit_one(file, method),
    };
    let dir = match &args.dir {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("fenestra-bench-{}", std::process::id())),
    };
    std::fs::create_dir_all(&dir).map_err(Failure::runtime)?;
    if cfg!(debug_assertions) {
        tracing::warn!("this is a debug build: figures mean little; use cargo run --release");
    }
    let scan = synthetic_scan(args.points);
    let formats = [
        (Format::Ptx, "ptx"),
        (Format::Pts, "pts"),
        (Format::Ply, "ply"),
        (Format::PcdCompressed, "pcd"),
        (Format::Las, "las"),
        (Format::Laz, "laz"),
        (Format::E57, "e57"),
    ];
    println!(
        "{:<16} {:>10} {:>10} {:>9} {:>10} {:>12}",
        "format", "points", "file MB", "seconds", "MB/s", "Mpoints/s"
    );
    for (format, ext) in formats {
        let path = dir.join(format!("bench.{ext}"));
        io::write_scan(&path, Some(format), &scan)?;
        let bytes = std::fs::metadata(&path).map_err(Failure::runtime)?.len();
        let mut best = f64::INFINITY;
        let mut count = 0;
        for _ in 0..args.repeat.max(1) {
            let start = Instant::now();
            let mut reader = io::open(&path, Some(format))?;
            count = 0;
            while let Some(batch) = reader.next_batch()? {
                count += batch.points.len();
            }
            best = best.min(start.elapsed().as_secs_f64());
        }
        let mb = bytes as f64 / 1e6;
        println!(
            "{:<16} {:>10} {:>10.1} {:>9.3} {:>10.1} {:>12.2}",
            format.name(),
            count,
            mb,
            best,
            mb / best,
            count as f64 / best / 1e6
        );
    }
    if args.dir.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = global;
    Ok(())
}

/// The building models named, or every .toml in fixtures/buildings,
/// loaded, each with its file's stem.
pub fn buildings(
    given: &[PathBuf],
) -> Result<Vec<(String, fenestra::building::Building)>, Failure> {
    let paths = if given.is_empty() {
        fixture_buildings()?
    } else {
        given.to_vec()
    };
    paths
        .iter()
        .map(|path| {
            let b = fenestra::building::Building::load(path).map_err(|e| Failure {
                error: e.into(),
                code: 2,
            })?;
            let name = path
                .file_stem()
                .map_or("?".into(), |s| s.to_string_lossy().into_owned());
            Ok((name, b))
        })
        .collect()
}

fn fixture_buildings() -> Result<Vec<PathBuf>, Failure> {
    let dir = std::fs::read_dir("fixtures/buildings").map_err(|e| Failure {
        error: anyhow::anyhow!(
            "fixtures/buildings: {e} (run from the repository, or name the models)"
        ),
        code: 2,
    })?;
    let mut paths: Vec<PathBuf> = dir
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    Ok(paths)
}
