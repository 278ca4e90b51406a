//! Marching-cubes case table, generated (not typed in) so that it is watertight by construction.
//!
//! Corner k of a cell sits at (k & 1, k >> 1 & 1, k >> 2 & 1); case bit k is set when corner k
//! is inside (field > iso). Edge e = 4 * axis + (the other two corner bits), from the corner with
//! bit `axis` clear. For every case, each cube face contributes segments between its crossed
//! edges: walking the face's corners counter-clockwise seen from outside, every maximal run of
//! inside corners gives one segment from the edge entering the run to the edge leaving it. An
//! ambiguous face (two diagonal inside corners) therefore always separates the inside corners,
//! and since that decision depends only on the face's four corners, both cells sharing a face
//! agree: the mesh has no cracks. Each crossed edge starts one segment and ends one, so the
//! segments close into loops, which are fanned into triangles wound with their normal pointing
//! from inside to outside.

/// Cell corner offsets (x, y, z) in {0, 1}.
pub const CORNERS: [[u32; 3]; 8] = {
    let mut c = [[0u32; 3]; 8];
    let mut k = 0;
    while k < 8 {
        c[k] = [(k & 1) as u32, ((k >> 1) & 1) as u32, ((k >> 2) & 1) as u32];
        k += 1;
    }
    c
};

/// Edge e: (axis, start corner).
pub const fn edge(e: usize) -> (usize, usize) {
    let axis = e / 4;
    let o = e % 4; // the other two bits, lower axis first
    let (b0, b1) = match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let corner = ((o & 1) << b0) | (((o >> 1) & 1) << b1);
    (axis, corner)
}

/// The corner at the end of edge e.
pub const fn edge_end(e: usize) -> usize {
    let (a, c) = edge(e);
    c | (1 << a)
}

fn edge_between(a: usize, b: usize) -> usize {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    let axis = (hi ^ lo).trailing_zeros() as usize;
    (0..12)
        .find(|&e| edge(e) == (axis, lo) && edge_end(e) == hi)
        .unwrap()
}

/// Corners of each face, counter-clockwise seen from outside the cell.
fn faces() -> [[usize; 4]; 6] {
    let mut out = [[0; 4]; 6];
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in 0..2 {
            let base = side << axis;
            let c = |du: usize, dv: usize| base | (du << u) | (dv << v);
            // (u, v, axis) is right-handed: u -> v is CCW seen from +axis.
            let ccw = [c(0, 0), c(1, 0), c(1, 1), c(0, 1)];
            out[axis * 2 + side] = if side == 1 {
                ccw
            } else {
                [ccw[0], ccw[3], ccw[2], ccw[1]]
            };
        }
    }
    out
}

/// Most triangles any case emits.
pub const MAX_TRIANGLES: usize = 6;

/// The table: for each case, triangles as edge triples (`u8::MAX` pads).
pub fn triangle_table() -> Vec<[u8; 3 * MAX_TRIANGLES]> {
    let faces = faces();
    (0..256usize)
        .map(|case| {
            let inside = |k: usize| case & (1 << k) != 0;
            // next[e] = edge following crossed edge e on its loop.
            let mut next = [usize::MAX; 12];
            for f in &faces {
                if f.iter().all(|&k| inside(k)) || f.iter().all(|&k| !inside(k)) {
                    continue;
                }
                for i in 0..4 {
                    // A run of inside corners starts at i when corner i-1 is outside.
                    if !inside(f[i]) || inside(f[(i + 3) % 4]) {
                        continue;
                    }
                    let mut j = i;
                    while inside(f[(j + 1) % 4]) {
                        j = (j + 1) % 4;
                    }
                    let enter = edge_between(f[(i + 3) % 4], f[i]);
                    let leave = edge_between(f[j], f[(j + 1) % 4]);
                    next[enter] = leave;
                }
            }
            let mut row = [u8::MAX; 3 * MAX_TRIANGLES];
            let mut n = 0;
            let mut seen = [false; 12];
            for start in 0..12 {
                if next[start] == usize::MAX || seen[start] {
                    continue;
                }
                let mut lp = vec![start];
                seen[start] = true;
                let mut e = next[start];
                while e != start {
                    seen[e] = true;
                    lp.push(e);
                    e = next[e];
                }
                for k in 1..lp.len() - 1 {
                    // Loop order winds counter-clockwise seen from outside the water
                    // (checked by the volume sign in tests/surface_cpu.rs).
                    row[n * 3] = lp[0] as u8;
                    row[n * 3 + 1] = lp[k] as u8;
                    row[n * 3 + 2] = lp[k + 1] as u8;
                    n += 1;
                }
            }
            row
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_are_consistent() {
        for e in 0..12 {
            let (a, c) = edge(e);
            assert_eq!(c & (1 << a), 0);
            assert_eq!(edge_between(c, edge_end(e)), e);
        }
    }

    #[test]
    fn every_crossed_edge_is_used_and_triangle_count_fits() {
        let t = triangle_table();
        for (case, row) in t.iter().enumerate() {
            let mut used = [false; 12];
            for &e in row.iter().filter(|&&e| e != u8::MAX) {
                used[e as usize] = true;
            }
            for (e, &u) in used.iter().enumerate() {
                let (_, a) = edge(e);
                let crossed = (case >> a & 1) != (case >> edge_end(e) & 1);
                assert_eq!(u, crossed, "case {case} edge {e}");
            }
        }
    }
}
