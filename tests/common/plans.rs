//! Plans compared as the tests mean "the same plan": the same stories,
//! and every wall of one within 1 cm and 0.2° of a wall of the other.

use serde_json::Value;

pub fn f(v: &Value) -> f64 {
    v.as_f64().expect("a number")
}

/// Every wall of `batch` has one in `live` within 1 cm and 0.2°, and back;
/// the stories are the same.
pub fn assert_same_plan(live: &Value, batch: &Value, what: &str) {
    let (ls, bs) = (
        live["stories"].as_array().unwrap(),
        batch["stories"].as_array().unwrap(),
    );
    assert_eq!(ls.len(), bs.len(), "{what}: stories {ls:?} vs {bs:?}");
    for (a, b) in ls.iter().zip(bs) {
        assert!(
            (f(&a["ceiling_z"]) - f(&b["ceiling_z"])).abs() <= 0.01,
            "{what}: {a} vs {b}"
        );
    }
    let walls = |p: &Value| p["walls"].as_array().unwrap().clone();
    let (lw, bw) = (walls(live), walls(batch));
    assert_eq!(lw.len(), bw.len(), "{what}: wall count");
    let matches = |a: &Value, b: &Value| {
        let (na, nb) = (&a["normal"], &b["normal"]);
        let angle = (f(&na[0]) * f(&nb[1]) - f(&na[1]) * f(&nb[0]))
            .atan2(f(&na[0]) * f(&nb[0]) + f(&na[1]) * f(&nb[1]))
            .abs();
        // Offset of b's ends from a's line.
        let d = |p: &Value| {
            (f(&p[0]) - f(&a["start"][0])) * f(&na[0]) + (f(&p[1]) - f(&a["start"][1])) * f(&na[1])
        };
        angle <= 0.2f64.to_radians() && d(&b["start"]).abs() <= 0.01 && d(&b["end"]).abs() <= 0.01
    };
    for b in &bw {
        assert!(
            lw.iter().any(|a| matches(a, b)),
            "{what}: batch wall {b} not live"
        );
    }
    for a in &lw {
        assert!(
            bw.iter().any(|b| matches(b, a)),
            "{what}: live wall {a} not in batch"
        );
    }
}
