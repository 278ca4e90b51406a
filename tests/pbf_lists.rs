//! PBF's neighbour lists packed two entries a word (`pbf2013::LIST_PACKED`, where the
//! capacity reaches `pbf2013::PACK_FROM`) give the water that whole-word lists give.

mod common;
use cascata::fluid::Rows;
use cascata::sph::pbf2013::{self, PbfParams};
use cascata::{GpuFluid, Particles, Solver};
use glam::Vec3;

/// `frames` default frames of a jittered block thrown at a wall, with lists packed where they
/// fit (`reach` LIST_REACH) or never (0): the particles, and how many lists were packed.
fn run(rows: Rows, reach: u32, pos: &[Vec3], vel: &[Vec3], frames: u32) -> (Particles, usize) {
    let gpu = common::gpu();
    let mut p = common::box_params(Vec3::new(0.4, 0.3, 0.3), pbf2013::PACK_FROM);
    p.solver = Solver::Pbf(PbfParams::default());
    let mut f = GpuFluid::new(&gpu, p).unwrap();
    f.set_rows(Some(rows));
    f.debug_set_list_reach(reach);
    f.spawn(pos, vel).unwrap();
    for _ in 0..frames {
        f.step(1.0 / 60.0).unwrap();
    }
    let packed = f.debug_read().unwrap().list_packed;
    assert_eq!(packed.len(), pos.len());
    (
        f.particles().unwrap(),
        packed.iter().filter(|&&q| q).count(),
    )
}

#[test]
fn packed_lists_give_the_water_whole_words_give() {
    let mut r = common::rng("packed_lists_give_the_water_whole_words_give");
    let pos = common::jittered_block(&mut r, Vec3::splat(0.03), [10, 8, 10], 0.02, 0.2);
    let vel = common::random_velocities(&mut r, pos.len(), 0.5)
        .into_iter()
        .map(|v| v + Vec3::new(1.0, 0.0, 0.0))
        .collect::<Vec<_>>();
    // Both readers of a packed list: a word at a time (one invocation a particle) and by
    // entries (LANES a particle).
    for rows in [Rows::Whole, Rows::Split] {
        let (a, packed) = run(rows, pbf2013::LIST_REACH, &pos, &vel, 6);
        let (b, whole) = run(rows, 0, &pos, &vel, 6);
        // 800 particles: every candidate lies within LIST_REACH of its particle.
        assert_eq!(packed, pos.len(), "{rows:?}: every list packed");
        assert_eq!(whole, 0, "{rows:?}: every list in whole words");
        assert_eq!(a.ids, b.ids);
        // The same neighbours summed: the same water but for rounding (one invocation a
        // particle sums in the same order, so only a GPU compiler's fused multiply-adds
        // differ; LANES of them split a packed list by words, so their partial sums group
        // the entries otherwise), which six frames of a splash grow to well under 1e-4 m; a
        // neighbour taken for another moves particles by millimetres.
        for k in 0..a.len() {
            let (dx, dv) = (
                a.positions[k].distance(b.positions[k]),
                a.velocities[k].distance(b.velocities[k]),
            );
            assert!(
                dx < 1e-4 && dv < 1e-2,
                "{rows:?}: particle {} off by {dx} m, {dv} m/s",
                a.ids[k]
            );
        }
    }
}
