//! Any set of points, however extreme, gives a plan: both methods end,
//! never panic, count every point, and count what lies far outside the
//! scan's bulk as outliers instead of fitting it.

mod common;

use common::{fenestra, fixture, path_str, stderr};
use fenestra::fit::{self, FitInput, Method, Plan};
use proptest::prelude::*;

fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -30.0..30.0f64,
        1 => -1e16..1e16f64,
        1 => prop_oneof![Just(1e300), Just(-1e300), Just(1e12), Just(-0.0)],
        1 => any::<f64>().prop_filter("finite", |v| v.is_finite()),
    ]
}

fn scan() -> impl Strategy<Value = FitInput> {
    let point = [coordinate(), coordinate(), coordinate()];
    (
        prop::collection::vec(point, 0..300),
        prop::collection::vec([-20.0..20.0f64, -20.0..20.0f64, 0.0..3.0f64], 1..3),
    )
        .prop_map(|(points, setups)| FitInput {
            setup_of: (0..points.len())
                .map(|i| (i % setups.len()) as u32)
                .collect(),
            points,
            setups,
        })
}

fn finite(plan: &Plan) -> bool {
    plan.walls.iter().all(|w| {
        w.start.iter().chain(&w.end).all(|v| v.is_finite())
            && w.z_min.is_finite()
            && w.z_max.is_finite()
    }) && plan.stories.iter().all(|s| s.ceiling_z.is_finite())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn both_methods_fit_any_points(input in scan()) {
        for method in [Method::Default, Method::Paper] {
            let plan = fit::fit(&input, method);
            prop_assert_eq!(plan.points.total, input.points.len() as u64);
            prop_assert!(plan.points.outliers + plan.points.explained <= plan.points.total);
            prop_assert!(finite(&plan), "{method:?}: {plan:?}");
            prop_assert!(serde_json::to_string(&plan).is_ok());
        }
    }
}

/// The two reproductions: one point at z = 1e12 made the default
/// method abort (a height histogram sized by it); one at x = 1e16 made the
/// paper's loop forever.
#[test]
fn one_stray_point_in_a_real_sized_scan_is_an_outlier() {
    let dir = tempfile::tempdir().unwrap();
    let clean = dir.path().join("b.ptx");
    let out = fenestra(&[
        "simulate",
        path_str(&fixture("buildings/b_hallway.toml")),
        "--out",
        path_str(&clean),
        "--points",
        "30000",
        "-q",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let reference: Plan =
        serde_json::from_slice(&fenestra(&["fit", path_str(&clean)]).stdout).unwrap();
    let text = std::fs::read_to_string(&clean).unwrap();
    for (stray, method) in [
        ("0.5 0.5 1e12 0.5", "default"),
        ("1e16 0.5 0.5 0.5", "paper"),
    ] {
        // The last point of the file (scanner-local, one row per block).
        let path = dir.path().join(format!("{method}.ptx"));
        let mut lines: Vec<&str> = text.lines().collect();
        let last = lines.len() - 1;
        lines[last] = stray;
        std::fs::write(&path, lines.join("\n") + "\n").unwrap();
        let out = fenestra(&["fit", "--method", method, path_str(&path)]);
        assert_eq!(out.status.code(), Some(0), "{method}: {}", stderr(&out));
        let plan: Plan = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(plan.points.outliers, 1, "{method}");
        assert!(
            plan.extent.iter().all(|v| v.abs() < 1e3),
            "{method}: {:?}",
            plan.extent
        );
        if method == "default" {
            assert_eq!(plan.walls.len(), reference.walls.len());
            assert_eq!(plan.stories.len(), reference.stories.len());
        }
    }
}
