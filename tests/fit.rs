//! Story and wall fitting, measured against simulator ground truth with
//! the metric of protocol/score.md, and on the real room scan.

mod common;

use common::{fenestra, fixture, path_str, stderr};
use fenestra::building::Building;
use fenestra::cloud::Scan;
use fenestra::fit::{FitInput, FloorSource, Method, Plan, fit};
use fenestra::io;
use fenestra::score::fixture::{realistic, small_scan};
use fenestra::score::{Score, score};
use fenestra::simulate::Truth;

const FIXTURES: [&str; 6] = [
    "a_office",
    "b_hallway",
    "c_four_sides",
    "d_rotated",
    "e_obstructed",
    "f_raw_street",
];

fn building(name: &str) -> Building {
    Building::load(&fixture(&format!("buildings/{name}.toml"))).unwrap()
}

fn simulate_small(name: &str) -> (FitInput, Truth) {
    small_scan(building(name), 1)
}

fn scored(name: &str, method: Method) -> (Plan, Score) {
    let (input, truth) = simulate_small(name);
    let plan = fit(&input, method);
    let s = score(&plan, &truth);
    (plan, s)
}

#[test]
fn default_method_on_every_small_fixture() {
    let (mut recalled, mut counted, mut precise, mut detected) = (0.0, 0.0, 0.0, 0.0);
    for name in FIXTURES {
        let (_, s) = scored(name, Method::Default);
        let o = &s.overall;
        eprintln!(
            "{name}: stories {}/{}, recall {:.3}, precision {:.3}, offset {:?} cm, angle {:?} deg, explained {:.3}",
            s.plan_stories,
            s.truth_stories,
            o.recall,
            o.precision,
            o.median_offset_cm,
            o.median_angle_deg,
            s.explained
        );
        // Stories exact, ceilings within 2 cm.
        assert_eq!(s.plan_stories, s.truth_stories, "{name}: stories");
        assert!(
            s.stories
                .iter()
                .all(|st| st.ceiling_error.is_some_and(|e| e.abs() < 0.02)),
            "{name}: ceilings"
        );
        // Sub-centimetre offsets and sub-0.2-degree angles (registration error
        // of the four-setup building included).
        assert!(o.median_offset_cm.unwrap() <= 1.0, "{name}: offset");
        assert!(o.median_angle_deg.unwrap() <= 0.2, "{name}: angle");
        assert!(o.precision >= 0.95, "{name}: precision {:.3}", o.precision);
        assert!(o.recall >= 0.95, "{name}: recall {:.3}", o.recall);
        if name != "f_raw_street" {
            assert!(s.explained >= 0.95, "{name}: explained {:.3}", s.explained);
        }
        recalled += o.recall * o.truth_walls as f64;
        counted += o.truth_walls as f64;
        precise += o.precision * o.detected_walls as f64;
        detected += o.detected_walls as f64;
    }
    assert!(
        recalled / counted >= 0.95,
        "pooled recall {:.3}",
        recalled / counted
    );
    assert!(
        precise / detected >= 0.98,
        "pooled precision {:.3}",
        precise / detected
    );
}

#[test]
fn the_default_method_beats_the_paper_as_written() {
    for name in ["a_office", "c_four_sides", "f_raw_street"] {
        let (_, d) = scored(name, Method::Default);
        let (paper_plan, p) = scored(name, Method::Paper);
        eprintln!(
            "{name}: paper recall {:.3} precision {:.3}; default {:.3} {:.3}",
            p.overall.recall, p.overall.precision, d.overall.recall, d.overall.precision
        );
        assert_eq!(paper_plan.method, "paper");
        assert!(
            d.overall.recall >= p.overall.recall && d.overall.precision > p.overall.precision,
            "{name}"
        );
        assert!(
            d.overall.median_angle_deg.unwrap()
                < p.overall.median_angle_deg.unwrap_or(f64::INFINITY).max(0.5)
        );
    }
}

#[test]
fn fitting_is_deterministic_and_independent_of_point_order() {
    let (input, _) = simulate_small("d_rotated");
    let a = fit(&input, Method::Default);
    let b = fit(&input, Method::Default);
    assert_eq!(a, b);
    // The same points in another order (a fixed stride permutation).
    let n = input.points.len();
    let stride = 7919;
    let order: Vec<usize> = (0..n).map(|i| (i * stride) % n).collect();
    // A permutation because the stride is a prime that does not divide n.
    assert!(n % stride != 0);
    let shuffled = FitInput {
        points: order.iter().map(|&i| input.points[i]).collect(),
        setup_of: order.iter().map(|&i| input.setup_of[i]).collect(),
        setups: input.setups.clone(),
    };
    let c = fit(&shuffled, Method::Default);
    assert_eq!(a.stories.len(), c.stories.len());
    assert_eq!(a.walls.len(), c.walls.len());
    for (w, v) in a.walls.iter().zip(&c.walls) {
        for k in 0..2 {
            assert!(
                (w.start[k] - v.start[k]).abs() < 1e-3 && (w.end[k] - v.end[k]).abs() < 1e-3,
                "{w:?} vs {v:?}"
            );
        }
        assert_eq!(w.stories, v.stories);
    }
    // The paper's method is reproducible for its seed.
    assert_eq!(fit(&input, Method::Paper), fit(&input, Method::Paper));
}

#[test]
fn room_scan1_has_its_four_walls_floor_and_ceiling() {
    let (scan, _): (Scan, _) = io::read_scan(&fixture("real/room_scan1.pcd"), None).unwrap();
    let mut input = FitInput::default();
    input.push_scan(&scan);
    let plan = fit(&input, Method::Default);
    assert_eq!(plan.stories.len(), 1);
    let st = &plan.stories[0];
    assert_eq!(
        st.floor_source,
        FloorSource::Seen,
        "the floor is seen from inside"
    );
    let height = st.ceiling_z - st.floor_z;
    // 2.94 m floor to ceiling (fixtures/real/README.md), within 1 cm.
    assert!((height - 2.94).abs() <= 0.01, "height {height}");
    // Walls near x = -2.7 and 8.1, y = -1.5 and 3.04.
    let near = |axis: usize, at: f64| {
        plan.walls.iter().any(|w| {
            let along_other = (w.start[1 - axis] - w.end[1 - axis]).abs();
            (w.start[axis] - at).abs() < 0.25
                && (w.end[axis] - at).abs() < 0.25
                && along_other > 1.0
        })
    };
    assert!(
        near(0, -2.7) && near(0, 8.1) && near(1, -1.5) && near(1, 3.04),
        "{:#?}",
        plan.walls
    );
}

#[test]
fn fit_cli_writes_every_plan_format() {
    let dir = tempfile::tempdir().unwrap();
    let scan = dir.path().join("b.ptx");
    let out = fenestra(&[
        "simulate",
        path_str(&fixture("buildings/b_hallway.toml")),
        "--out",
        path_str(&scan),
        "--points",
        "40000",
        "-q",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    for ext in ["json", "png", "svg", "geojson", "dxf"] {
        let path = dir.path().join(format!("plan.{ext}"));
        let out = fenestra(&["fit", path_str(&scan), "-o", path_str(&path)]);
        assert_eq!(out.status.code(), Some(0), "{ext}: {}", stderr(&out));
        assert!(std::fs::metadata(&path).unwrap().len() > 100, "{ext}");
    }
    let plan: Plan =
        serde_json::from_slice(&std::fs::read(dir.path().join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan.method, "default");
    let svg = std::fs::read_to_string(dir.path().join("plan.svg")).unwrap();
    assert_eq!(svg.matches("class=\"wall\"").count(), plan.walls.len());
    assert!(svg.contains("class=\"setup\"") && svg.contains("class=\"scale\""));
    let geo: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("plan.geojson")).unwrap()).unwrap();
    assert_eq!(geo["features"].as_array().unwrap().len(), plan.walls.len());
    let dxf = std::fs::read_to_string(dir.path().join("plan.dxf")).unwrap();
    assert_eq!(
        dxf.matches("\nLINE\r\n").count() + dxf.matches("\nLINE\n").count(),
        plan.walls.len() + plan.walls.iter().map(|w| w.openings.len()).sum::<usize>()
    );
    // Without -o: JSON on stdout; the paper's method on request.
    let out = fenestra(&["fit", "--method", "paper", path_str(&scan)]);
    let paper: Plan = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(paper.method, "paper");
    let out = fenestra(&[
        "fit",
        path_str(&scan),
        "-o",
        path_str(&dir.path().join("plan.txt")),
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn score_cli_prints_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let (scan, truth, plan) = (
        dir.path().join("e.ptx"),
        dir.path().join("e.json"),
        dir.path().join("plan.json"),
    );
    let b = fixture("buildings/e_obstructed.toml");
    let out = fenestra(&[
        "simulate",
        path_str(&b),
        "--out",
        path_str(&scan),
        "--truth",
        path_str(&truth),
        "--points",
        "60000",
        "-q",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(
        fenestra(&["fit", path_str(&scan), "-o", path_str(&plan)])
            .status
            .code(),
        Some(0)
    );
    let out = fenestra(&["score", path_str(&plan), path_str(&truth)]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("stories: truth 2, plan 2"), "{text}");
    assert!(text.lines().any(|l| l.starts_with("all")), "{text}");
    let out = fenestra(&["score", "--json", path_str(&plan), path_str(&truth)]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["truth_stories"], 2);
}

/// A small checker for the subset of JSON Schema that
/// protocol/plan.schema.json uses: types, required fields, enums, array
/// items and lengths.
fn conforms(value: &serde_json::Value, schema: &serde_json::Value, at: &str) -> Result<(), String> {
    use serde_json::Value;
    if let Some(options) = schema.get("enum").and_then(Value::as_array)
        && !options.contains(value)
    {
        return Err(format!("{at}: {value} not in {options:?}"));
    }
    let types: Vec<&str> = match schema.get("type") {
        Some(Value::String(t)) => vec![t.as_str()],
        Some(Value::Array(ts)) => ts.iter().filter_map(Value::as_str).collect(),
        _ => Vec::new(),
    };
    let type_ok = types.is_empty()
        || types.iter().any(|t| match *t {
            "object" => value.is_object(),
            "array" => value.is_array(),
            "number" => value.is_number(),
            "integer" => value.is_u64() || value.is_i64(),
            "null" => value.is_null(),
            "string" => value.is_string(),
            "boolean" => value.is_boolean(),
            _ => false,
        });
    if !type_ok {
        return Err(format!("{at}: {value} is not {types:?}"));
    }
    if let (Some(obj), Some(required)) = (
        value.as_object(),
        schema.get("required").and_then(Value::as_array),
    ) {
        for r in required.iter().filter_map(Value::as_str) {
            if !obj.contains_key(r) {
                return Err(format!("{at}: missing {r}"));
            }
        }
    }
    if let (Some(obj), Some(props)) = (
        value.as_object(),
        schema.get("properties").and_then(Value::as_object),
    ) {
        for (k, sub) in props {
            if let Some(v) = obj.get(k) {
                conforms(v, sub, &format!("{at}.{k}"))?;
            }
        }
    }
    if let Some(items) = value.as_array() {
        let len = items.len() as u64;
        if schema
            .get("minItems")
            .and_then(Value::as_u64)
            .is_some_and(|m| len < m)
            || schema
                .get("maxItems")
                .and_then(Value::as_u64)
                .is_some_and(|m| len > m)
        {
            return Err(format!("{at}: {len} items"));
        }
        if let Some(sub) = schema.get("items") {
            for (i, v) in items.iter().enumerate() {
                conforms(v, sub, &format!("{at}[{i}]"))?;
            }
        }
    }
    Ok(())
}

#[test]
fn plans_of_both_methods_conform_to_the_published_schema() {
    let schema: serde_json::Value = serde_json::from_slice(
        &std::fs::read(common::repo().join("protocol/plan.schema.json")).unwrap(),
    )
    .unwrap();
    let (input, _) = simulate_small("e_obstructed");
    for method in [Method::Default, Method::Paper] {
        let plan = serde_json::to_value(fit(&input, method)).unwrap();
        conforms(&plan, &schema, "plan").unwrap();
    }
    // The checker does reject what the schema forbids.
    let broken = serde_json::json!({ "method": "guess" });
    assert!(conforms(&broken, &schema, "plan").is_err());
}
