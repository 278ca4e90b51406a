//! The layer passes' draw calls and depth bands. A pass draws its solids in a few instanced
//! calls, one for each size class of mesh, instead of one call a solid. Every instance
//! carries its mesh's range in the mesh buffer, which the vertex shader reads itself
//! (`raster.wgsl`); a call draws [`bucket`]`(count)` vertices of each of its instances, the
//! ones past an instance's own count put outside the clip volume. 100 bodies in three slots
//! take 6 calls a frame instead of 200, whatever their shapes (each collider has a mesh of
//! its own).

use std::ops::Range;

/// The pass that draws a solid: the ground layer's, or a moving slot's (its top and its
/// bottom pass).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PassOf {
    Ground,
    Slot(u32),
}

/// One draw call: `vertices` vertices of each instance in `instances` (positions in the
/// instance order of [`plan_draws`]), in the pass `pass`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Draw {
    pub pass: PassOf,
    pub vertices: u32,
    pub instances: Range<u32>,
}

/// Vertices drawn for a mesh of `count` vertices (a triangle list): 3 x 2^k, the smallest
/// such at or above `count`. A call so wastes less than half the vertices it runs (a
/// box's 36 in 48), and meshes up to 2^31 vertices fall into at most 30 classes.
pub fn bucket(count: u32) -> u32 {
    3 * count.div_ceil(3).max(1).next_power_of_two()
}

/// The order in which to write the instances of `solids` (each its pass and its mesh's
/// vertex count) and the draw calls over that order: the solids sorted by pass, then by
/// [`bucket`], the given order kept among equals (the same input gives the same calls), one
/// call for each run of equal (pass, bucket). Solids with an empty mesh get no instance.
pub fn plan_draws(solids: &[(PassOf, u32)]) -> (Vec<usize>, Vec<Draw>) {
    let mut order = Vec::with_capacity(solids.len());
    order.extend((0..solids.len()).filter(|&k| solids[k].1 > 0));
    let class = |k: usize| (solids[k].0, bucket(solids[k].1));
    order.sort_by_key(|&k| class(k));
    let mut draws: Vec<Draw> = Vec::new();
    for (at, &k) in order.iter().enumerate() {
        let (pass, vertices) = class(k);
        match draws.last_mut() {
            Some(d) if d.pass == pass && d.vertices == vertices => d.instances.end += 1,
            _ => draws.push(Draw {
                pass,
                vertices,
                instances: at as u32..at as u32 + 1,
            }),
        }
    }
    (order, draws)
}

/// The depth range (near, far) of layer pass `pass` of `count` in a frame: the bands run from
/// [1 - 1/count, 1] for the first pass towards 0, each strictly nearer than all before it
/// (its far end a thousandth of a band short of the previous band's near end). The depth
/// attachment is cleared once, by the first pass; a later pass's fragments (depth test
/// `Less`) then always pass against what the earlier passes left and are tested only against
/// each other, as after a clear of their own. A render pass's depth clear costs 82 us at
/// 1024^2 on an H100 (BENCHMARKS.md run 21a), one a pass. The narrowest band, 1/9 (a ground
/// pass and two for each of the [`super::MOVING_SLOTS`] slots), holds about 10^6 float depths
/// near 1: over the layers' depth range (the domain's height plus 20 m) that is a few
/// hundredths of a millimetre, the finest height difference the depth test tells apart.
pub fn depth_band(pass: usize, count: usize) -> (f32, f32) {
    let band = 1.0 / count.max(1) as f32;
    let far = 1.0 - pass as f32 * band;
    (far - band * (1.0 - 1e-3), far)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_hold_their_meshes_with_less_than_half_to_spare() {
        for count in (3..30_000).step_by(3).chain([3 << 20, (3 << 20) + 3]) {
            let b = bucket(count);
            assert!(b >= count && b.is_multiple_of(3), "{count} -> {b}");
            assert!(b < 2 * count, "{count} -> {b}");
            assert!((b / 3).is_power_of_two());
        }
    }
}
