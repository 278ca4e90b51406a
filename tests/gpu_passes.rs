//! Every GPU pass against its CPU twin on fresh random input.

mod common;
use cascata::fluid::{Rows, Stage};
use cascata::gpu::{GpuArray, PassCommands, PrefixScan, ReadbackRing};
use cascata::sph::grid::{GridSpec, NeighbourGrid, exclusive_scan};
use cascata::sph::muller2003::{self, flag};
use cascata::{FluidParams, GpuFluid, OpenSides, Solver};
use glam::Vec3;
use rand::Rng;

fn v3(a: &[f32; 4]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

#[test]
fn prefix_scan_matches_cpu() {
    let gpu = common::gpu();
    let mut r = common::rng("prefix_scan_matches_cpu");
    // One block; two dispatches (the offsets from the preceding block totals) up to 4096
    // blocks; past that a hierarchy of levels (4 098 block totals, then 5). Sizes off the
    // block size.
    let levels = |n: u32| if n <= 4096 * 1024 { 1 } else { 3 };
    for n in [
        1u32, 777, 1024, 1025, 70_001, 1_100_000, 4_194_304, 4_195_329,
    ] {
        let data: Vec<u32> = (0..n).map(|_| r.random_range(0..64)).collect();
        let buf = GpuArray::from_slice(&gpu, "scan test", &data, wgpu::BufferUsages::empty());
        let scan = PrefixScan::new(&gpu, buf.raw(), n);
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        let mut pass = PassCommands::default();
        scan.encode(&mut pass);
        pass.record(&mut enc, None, "scan");
        gpu.submit([enc.finish()]);
        let got = buf.read(&gpu, n as u64).unwrap();
        let mut want = data.clone();
        exclusive_scan(&mut want);
        assert_eq!(got, want, "n = {n} ({} levels)", scan.levels());
        assert_eq!(scan.levels(), levels(n), "n = {n}");
        // The consuming scan: the same offsets in another buffer, the source left zeroed
        // (both one element longer than scanned, as the grid's are: that element untouched).
        let mut src = data.clone();
        src.push(r.random_range(1..64));
        let from = GpuArray::from_slice(&gpu, "scan src", &src, wgpu::BufferUsages::empty());
        let junk: Vec<u32> = (0..=n).map(|_| r.random()).collect();
        let to = GpuArray::from_slice(&gpu, "scan dst", &junk, wgpu::BufferUsages::empty());
        let scan = PrefixScan::consuming(&gpu, from.raw(), to.raw(), n);
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        let mut pass = PassCommands::default();
        scan.encode(&mut pass);
        pass.record(&mut enc, None, "scan");
        gpu.submit([enc.finish()]);
        let got = to.read(&gpu, n as u64 + 1).unwrap();
        assert_eq!(got[..n as usize], want[..], "consuming, n = {n}");
        assert_eq!(got[n as usize], junk[n as usize], "past n, n = {n}");
        let left = from.read(&gpu, n as u64 + 1).unwrap();
        assert!(
            left[..n as usize].iter().all(|&x| x == 0),
            "source not zeroed, n = {n}"
        );
        assert_eq!(left[n as usize], src[n as usize], "past n, n = {n}");
    }
}

#[test]
fn readback_ring_returns_the_prefix_recorded() {
    // A ring of 3 slots over a buffer of random words; each frame records a random prefix
    // (bytes not a multiple of 4 round up) or the whole buffer, with new contents, and gets
    // back exactly those bytes, oldest first, tagged with their frame.
    let gpu = common::gpu();
    let mut r = common::rng("readback_ring_returns_the_prefix_recorded");
    let words = r.random_range(1..5000u64);
    let mut ring = ReadbackRing::new("ring test", words * 4, 3);
    for frame in 0..6u32 {
        let data: Vec<u32> = (0..words).map(|_| r.random()).collect();
        let buf = GpuArray::from_slice(&gpu, "ring src", &data, wgpu::BufferUsages::empty());
        let bytes = if frame % 3 == 2 {
            words * 4
        } else {
            r.random_range(1..=words * 4)
        };
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        assert!(ring.record_prefix(&gpu, &mut enc, buf.raw(), bytes, (frame, bytes)));
        gpu.submit([enc.finish()]);
        ring.submitted();
        gpu.wait().unwrap();
        ring.settle(&gpu).unwrap();
        let mut got = Vec::new();
        ring.drain(|meta, b| got.push((meta, b.to_vec())));
        assert_eq!(
            got.len(),
            1,
            "frame {frame}: {} copies came back",
            got.len()
        );
        let ((f, n), b) = &got[0];
        assert_eq!((*f, *n), (frame, bytes));
        let want: &[u8] = bytemuck::cast_slice(&data);
        assert_eq!(b.len() as u64, bytes.div_ceil(4) * 4, "frame {frame}");
        assert_eq!(&b[..], &want[..b.len()], "frame {frame}: bytes differ");
    }
}

#[test]
fn grid_matches_cpu_counting_sort() {
    let (mut f, p, pos, _) = common::random_fluid(
        "grid_matches_cpu_counting_sort",
        1200,
        OpenSides::default(),
        Solver::Wcsph,
    );
    // Built twice: the second build counts from the zeros the first one's scan left, and
    // re-sorting sorted particles gives the same order.
    f.debug_stages(1e-4, &[Stage::Grid, Stage::Grid]).unwrap();
    let d = f.debug_read().unwrap();
    let cpu = NeighbourGrid::build(GridSpec::new(&p), &pos);
    assert_eq!(d.count as usize, pos.len());
    assert_eq!(d.cell_start, cpu.cell_start, "cell starts");
    // The same order: by cell, then id (the GPU's atomics are undone by the stable pass; the
    // CPU's counting sort is stable and its input is in id order, ids being spawn indices).
    assert_eq!(d.ids, cpu.order, "order within cells");
    // Data moved with its id.
    for k in 0..d.count as usize {
        assert_eq!(v3(&d.pos[k]), pos[d.ids[k] as usize]);
    }
}

#[test]
fn density_and_neighbour_counts_match_cpu() {
    let (mut f, p, _, _) = common::random_fluid(
        "density_and_neighbour_counts_match_cpu",
        1500,
        OpenSides::default(),
        Solver::Wcsph,
    );
    f.debug_stages(1e-4, &[Stage::Grid, Stage::Density])
        .unwrap();
    let d = f.debug_read().unwrap();
    let sorted: Vec<Vec3> = d.pos.iter().map(v3).collect();
    let grid = NeighbourGrid::build(GridSpec::new(&p), &sorted);
    let resorted: Vec<Vec3> = grid.order.iter().map(|&i| sorted[i as usize]).collect();
    let (rho, nbr) = muller2003::density(&grid, &resorted, &p);
    // Guard band: a pair within 1e-5 h of r = h may fall either side in f32 on either device.
    let h2 = p.h * p.h;
    let mut checked = 0;
    for (k, &i) in grid.order.iter().enumerate() {
        let i = i as usize;
        let rel = (d.density[i] - rho[k]).abs() / rho[k];
        assert!(
            rel < 1e-4,
            "particle {i}: gpu {} cpu {}",
            d.density[i],
            rho[k]
        );
        let near_h = sorted
            .iter()
            .any(|&x| ((x - sorted[i]).length_squared() / h2 - 1.0).abs() < 2e-5);
        if !near_h {
            assert_eq!(d.neighbours[i], nbr[k], "neighbours of particle {i}");
            checked += 1;
        }
    }
    assert!(
        checked > pos_len_fraction(sorted.len()),
        "too few particles outside the guard band"
    );
}

fn pos_len_fraction(n: usize) -> usize {
    n * 9 / 10
}

#[test]
fn forces_match_cpu() {
    for split in [false, true] {
        forces_case(split);
    }
}

fn forces_case(split: bool) {
    let (mut f, p, _, _) = common::random_fluid(
        "forces_match_cpu",
        1500,
        OpenSides::default(),
        Solver::Wcsph,
    );
    f.set_rows(Some(if split { Rows::Split } else { Rows::Whole }));
    f.debug_stages(1e-4, &[Stage::Grid, Stage::Density, Stage::Forces])
        .unwrap();
    let d = f.debug_read().unwrap();
    let sorted: Vec<Vec3> = d.pos.iter().map(v3).collect();
    let vel: Vec<Vec3> = d.vel.iter().map(v3).collect();
    let grid = NeighbourGrid::build(GridSpec::new(&p), &sorted);
    let rp: Vec<Vec3> = grid.order.iter().map(|&i| sorted[i as usize]).collect();
    let rv: Vec<Vec3> = grid.order.iter().map(|&i| vel[i as usize]).collect();
    let (rho, _) = muller2003::density(&grid, &rp, &p);
    let (acc, scale) = muller2003::accelerations(&grid, &rp, &rv, &rho, &p);
    let mut worst = 0.0f32;
    for (k, &i) in grid.order.iter().enumerate() {
        let g = v3(&d.accel[i as usize]);
        // Error of the force sum against the sum of its terms' magnitudes.
        let err = (g - acc[k]).length() / (scale[k] + p.gravity.length());
        worst = worst.max(err);
    }
    assert!(
        worst < 1e-4,
        "split {split}: worst normalised force error {worst}"
    );
    let amax = acc.iter().map(|a| a.length()).fold(0.0, f32::max);
    assert!(
        (d.state.a_max - amax).abs() <= 1e-4 * amax,
        "a_max {} vs {amax}",
        d.state.a_max
    );
}

#[test]
fn integrate_and_walls_match_cpu() {
    let open = OpenSides {
        pos_x: true,
        neg_z: true,
        ..Default::default()
    };
    let (mut f, p, _, _) =
        common::random_fluid("integrate_and_walls_match_cpu", 1500, open, Solver::Wcsph);
    f.debug_stages(2e-3, &[Stage::Grid, Stage::Density, Stage::Forces])
        .unwrap();
    let before = f.debug_read().unwrap();
    f.debug_stages(2e-3, &[Stage::Integrate]).unwrap();
    let after = f.debug_read().unwrap();
    let mut pos: Vec<Vec3> = before.pos.iter().map(v3).collect();
    let mut vel: Vec<Vec3> = before.vel.iter().map(v3).collect();
    let acc: Vec<Vec3> = before.accel.iter().map(v3).collect();
    let mut flags = vec![flag::ALIVE; pos.len()];
    let rep = muller2003::integrate(&mut pos, &mut vel, &mut flags, &acc, 2e-3, &p);
    assert!(
        rep.escaped > 0 && rep.max_penetration > 0.0,
        "input should hit walls: {rep:?}"
    );
    for i in 0..pos.len() {
        assert_eq!(after.pos[i][3], flags[i], "flag of {i}");
        assert!((v3(&after.pos[i]) - pos[i]).length() < 1e-5, "pos {i}");
        assert!(
            (v3(&after.vel[i]) - vel[i]).length() < 1e-4 * (1.0 + vel[i].length()),
            "vel {i}"
        );
    }
    assert_eq!(after.state.removed_escaped, rep.escaped);
    assert_eq!(after.state.pending, rep.escaped);
    assert!((after.state.penetration - rep.max_penetration).abs() < 1e-6);
    assert!((after.state.v_max - rep.v_max).abs() < 1e-4 * rep.v_max);
}

#[test]
fn neighbour_search_at_exactly_h() {
    // h a power of two so that |x_j - x_i| = h is exact in f32 on both devices.
    let gpu = common::gpu();
    let h = 0.0625f32;
    let p = FluidParams {
        spacing: h / 2.0,
        h,
        ..common::box_params(Vec3::ONE, 64)
    };
    let c = Vec3::splat(0.5);
    let dirs = [Vec3::X, Vec3::Y, Vec3::Z, Vec3::new(0.6, 0.8, 0.0)];
    for (scale, want) in [(1.0f32, 1u32), (1.0 - 1e-4, 2), (1.0 + 1e-4, 1)] {
        for dir in dirs {
            let pos = [c, c + dir * (h * scale)];
            let mut f = GpuFluid::new(&gpu, p).unwrap();
            f.spawn(&pos, &[Vec3::ZERO; 2]).unwrap();
            f.debug_stages(1e-4, &[Stage::Grid, Stage::Density])
                .unwrap();
            let d = f.debug_read().unwrap();
            assert_eq!(d.neighbours, vec![want; 2], "r = h * {scale} along {dir}");
            let grid = NeighbourGrid::build(GridSpec::new(&p), &pos);
            let sorted: Vec<Vec3> = grid.order.iter().map(|&i| pos[i as usize]).collect();
            let (_, n) = muller2003::density(&grid, &sorted, &p);
            assert_eq!(n, vec![want; 2], "cpu, r = h * {scale} along {dir}");
        }
    }
}
