//! The heightmap's draw calls (`heightmap::passes`): every solid drawn once, in its pass, in
//! a call of its size class; one call for each (pass, size class).

mod common;
use cascata::heightmap::passes::{PassOf, bucket, plan_draws};
use rand::Rng;

#[test]
fn every_solid_is_drawn_once_in_its_pass() {
    // The layer passes' draw calls (`heightmap::passes`): random solids in the ground pass
    // and four slots, with meshes of boxes, balls, hulls and none.
    let mut r = common::rng("every_solid_is_drawn_once_in_its_pass");
    for _ in 0..50 {
        let n = r.random_range(0..200);
        let solids: Vec<(PassOf, u32)> = (0..n)
            .map(|_| {
                let pass = match r.random_range(0..5) {
                    4 => PassOf::Ground,
                    k => PassOf::Slot(k),
                };
                // Boxes, balls, hulls, an empty mesh now and then.
                let count = match r.random_range(0..4) {
                    0 => 36,
                    1 => 3 * r.random_range(0..3000),
                    _ => 3 * r.random_range(1..200),
                };
                (pass, count)
            })
            .collect();
        let (order, draws) = plan_draws(&solids);
        let drawn: Vec<usize> = (0..n).filter(|&k| solids[k].1 > 0).collect();
        let mut seen = vec![0u32; n];
        for d in &draws {
            assert!(!d.instances.is_empty());
            for at in d.instances.clone() {
                let k = order[at as usize];
                seen[k] += 1;
                assert_eq!(solids[k].0, d.pass, "solid {k} in another pass");
                assert!(solids[k].1 <= d.vertices, "solid {k} cut short");
                assert!(
                    d.vertices < 2 * solids[k].1,
                    "solid {k} in too large a call"
                );
            }
        }
        for k in 0..n {
            assert_eq!(seen[k], (solids[k].1 > 0) as u32, "solid {k}");
        }
        assert_eq!(order.len(), drawn.len());
        // One call for each (pass, size class) present, the runs contiguous.
        let mut classes: Vec<(PassOf, u32)> = drawn
            .iter()
            .map(|&k| (solids[k].0, bucket(solids[k].1)))
            .collect();
        classes.sort();
        classes.dedup();
        assert_eq!(draws.len(), classes.len());
        let mut end = 0;
        for d in &draws {
            assert_eq!(d.instances.start, end);
            end = d.instances.end;
        }
        assert_eq!(end as usize, order.len());
        // The given order kept among equals.
        for d in &draws {
            let ks: Vec<usize> = d.instances.clone().map(|a| order[a as usize]).collect();
            assert!(ks.windows(2).all(|w| w[0] < w[1]));
        }
    }
}
