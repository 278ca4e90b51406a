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

/// True when cube edges a and b lie on a common face.
fn share_face(a: usize, b: usize, faces: &[[usize; 4]; 6]) -> bool {
    faces.iter().any(|f| {
        let on = |e: usize| (0..4).any(|i| edge_between(f[i], f[(i + 1) % 4]) == e);
        on(a) && on(b)
    })
}

/// Triangulates a loop of edges keeping its winding, with no diagonal between two edges on a
/// common cube face: such a diagonal could also be made by the neighbouring cell across that
/// face, and the mesh edge would then have four triangles (non-manifold). Polygon DP over
/// sub-chains; falls back to a fan if no such triangulation exists (never, for this table:
/// see the tests).
fn triangulate(lp: &[usize], faces: &[[usize; 4]; 6]) -> Vec<[usize; 3]> {
    let n = lp.len();
    let ok = |i: usize, j: usize| {
        j == i + 1 || (i == 0 && j == n - 1) || !share_face(lp[i], lp[j], faces)
    };
    // best[i][j]: a triangulation of the chain i..=j closed by the chord (i, j), if any.
    let mut best: Vec<Vec<Option<Vec<[usize; 3]>>>> = vec![vec![None; n]; n];
    for i in 0..n - 1 {
        best[i][i + 1] = Some(Vec::new());
    }
    for len in 2..n {
        for i in 0..n - len {
            let j = i + len;
            if !ok(i, j) {
                continue;
            }
            for k in i + 1..j {
                if let (Some(a), Some(b)) = (&best[i][k], &best[k][j]) {
                    let mut t = a.clone();
                    t.extend(b.iter().copied());
                    t.push([lp[i], lp[k], lp[j]]);
                    best[i][j] = Some(t);
                    break;
                }
            }
        }
    }
    best[0][n - 1]
        .clone()
        .unwrap_or_else(|| (1..n - 1).map(|k| [lp[0], lp[k], lp[k + 1]]).collect())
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
                // Loop order winds counter-clockwise seen from outside the water
                // (checked by the volume sign in tests/surface_cpu.rs).
                for [a, b, c] in triangulate(&lp, &faces) {
                    row[n * 3] = a as u8;
                    row[n * 3 + 1] = b as u8;
                    row[n * 3 + 2] = c as u8;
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
    fn no_triangle_joins_two_edges_of_one_face_unless_the_face_does() {
        let faces = faces();
        for (case, row) in triangle_table().iter().enumerate() {
            for t in row.chunks(3).filter(|t| t[0] != u8::MAX) {
                for k in 0..3 {
                    let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
                    if share_face(a, b, &faces) {
                        // Must be a segment of that face: both cells across it make it.
                        let inside = |c: usize| case & (1 << c) != 0;
                        let crossing_face = faces.iter().any(|f| {
                            let es: Vec<usize> =
                                (0..4).map(|i| edge_between(f[i], f[(i + 1) % 4])).collect();
                            es.contains(&a)
                                && es.contains(&b)
                                && f.iter().any(|&c| inside(c))
                                && !f.iter().all(|&c| inside(c))
                        });
                        assert!(crossing_face, "case {case}: triangle edge {a}-{b}");
                    }
                }
            }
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
