//! The `info`, `convert` and `bench ingest --external` subcommands as a user
//! runs them.

mod common;

use common::{fenestra, fixture, path_str, stderr};
use serde_json::Value;

#[test]
fn info_json_reports_format_setups_poses_counts_extent_and_intensity() {
    let out = fenestra(&["info", "--json", path_str(&fixture("scans/two_blocks.ptx"))]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["format"], "ptx");
    assert_eq!(v["points"], 8);
    assert_eq!(v["skipped"]["missing"], 2);
    let setups = v["setups"].as_array().unwrap();
    assert_eq!(setups.len(), 2);
    assert_eq!(
        setups[0]["translation"],
        serde_json::json!([10.0, 20.0, 1.0])
    );
    assert!((setups[0]["heading_deg"].as_f64().unwrap() - 90.0).abs() < 1e-9);
    assert!((setups[1]["heading_deg"].as_f64().unwrap() - 30.0).abs() < 1e-6);
    assert_eq!(setups[1]["points"], 4);
    assert_eq!(v["bbox"]["max"][2], 4.0);
    assert!((v["intensity"]["min"].as_f64().unwrap() - 0.1).abs() < 1e-6);
    assert_eq!(v["intensity"]["max"], 1.0);
}

#[test]
fn info_text_lists_each_file_and_its_setups() {
    let out = fenestra(&[
        "info",
        path_str(&fixture("real/pumpAVisualReferenceImage.e57")),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("format     e57"), "{text}");
    assert!(text.contains("points     155201"), "{text}");
    assert!(text.contains("0 \"pumpA\": 155201 points"), "{text}");
}

#[test]
fn convert_keeps_setups_and_poses_from_ptx_to_e57_and_back() {
    let dir = tempfile::tempdir().unwrap();
    let e57 = dir.path().join("scan.e57");
    let ptx = dir.path().join("again.ptx");
    let out = fenestra(&[
        "convert",
        path_str(&fixture("scans/two_blocks.ptx")),
        path_str(&e57),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(String::from_utf8_lossy(&out.stdout).contains("8 points in 2 setups (2 skipped)"));
    let out = fenestra(&["-q", "convert", path_str(&e57), path_str(&ptx)]);
    assert_eq!(out.status.code(), Some(0));
    assert!(out.stdout.is_empty(), "--quiet prints nothing");
    let a: Value = serde_json::from_slice(
        &fenestra(&["info", "--json", path_str(&fixture("scans/two_blocks.ptx"))]).stdout,
    )
    .unwrap();
    let b: Value =
        serde_json::from_slice(&fenestra(&["info", "--json", path_str(&ptx)]).stdout).unwrap();
    for (sa, sb) in a["setups"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["setups"].as_array().unwrap())
    {
        assert_eq!(sa["points"], sb["points"]);
        for k in 0..3 {
            let d = sa["translation"][k].as_f64().unwrap() - sb["translation"][k].as_f64().unwrap();
            assert!(d.abs() < 1e-6);
        }
        let dh = sa["heading_deg"].as_f64().unwrap() - sb["heading_deg"].as_f64().unwrap();
        assert!(dh.abs() < 1e-6);
    }
}

#[test]
fn convert_to_a_format_named_by_flag_overrides_the_extension() {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("cloud.pcd");
    let out = fenestra(&[
        "convert",
        "--to",
        "pcd-ascii",
        path_str(&fixture("scans/two_blocks.ptx")),
        path_str(&out_path),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = std::fs::read_to_string(&out_path).unwrap();
    assert!(text.contains("DATA ascii"));
}

#[test]
fn serve_refuses_a_zero_interval_naming_the_key_and_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("fenestra.toml");
    for (text, key, line) in [
        (
            "[clients]\nstatus_interval_ms = 0\n",
            "clients.status_interval_ms",
            2,
        ),
        ("[store]\nvoxel = -1.0\n", "store.voxel", 2),
        ("\n[http]\nmax_connections = 0\n", "http.max_connections", 3),
    ] {
        std::fs::write(&config, text).unwrap();
        let out = fenestra(&[
            "serve",
            "--scanner",
            "tcp://127.0.0.1:9",
            "--config",
            path_str(&config),
        ]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains(&format!("line {line}: {key}: must be from")),
            "{err}"
        );
    }
}

/// The external ingest bench runs the daemon and the fake scanner as
/// processes of their own and reports a row for each size (its figures
/// are the README's; here only that it runs and counts what it sent).
#[test]
fn bench_ingest_external_starts_both_processes_and_reports_what_they_did() {
    let out = fenestra(&[
        "bench",
        "ingest",
        "--external",
        "--building",
        path_str(&fixture("buildings/b_hallway.toml")),
        "--sizes",
        "20000",
        "--seed",
        "7",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    let row: Vec<&str> = text.lines().nth(1).unwrap().split_whitespace().collect();
    let (received, stored): (u64, u64) = (row[0].parse().unwrap(), row[1].parse().unwrap());
    assert!(
        received > 10_000 && stored > 0 && stored <= received,
        "{text}"
    );
    assert!(row.contains(&"M/s") && row.contains(&"ms"), "{text}");
}
