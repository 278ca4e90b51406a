//! Kernel properties: normalisation, derivative constants, compact support, wall integrals.

mod common;
use cascata::sph::kernels::SmoothingKernels;
use cascata::sph::walls;
use cascata::{FluidParams, PbfParams, Solver};
use rand::Rng;
use std::f64::consts::PI;

const H: f32 = 0.04;

/// int_0^h 4 pi r^2 f(r) dr by composite Simpson in f64.
fn radial_integral(f: impl Fn(f32) -> f32, h: f32) -> f64 {
    let n = 20000;
    let dr = h as f64 / n as f64;
    let g = |i: usize| {
        let r = i as f64 * dr;
        4.0 * PI * r * r * f(r as f32) as f64
    };
    let mut s = g(0) + g(n);
    for i in 1..n {
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * g(i);
    }
    s * dr / 3.0
}

#[test]
fn poly6_spiky_and_visc_integrate_to_one() {
    let k = SmoothingKernels::new(H);
    let poly6 = radial_integral(|r| k.poly6(r * r), H);
    let spiky = radial_integral(|r| k.spiky(r), H);
    let visc = radial_integral(|r| k.visc(r), H);
    assert!((poly6 - 1.0).abs() < 1e-4, "poly6 integral {poly6}");
    assert!((spiky - 1.0).abs() < 1e-4, "spiky integral {spiky}");
    assert!((visc - 1.0).abs() < 1e-3, "visc integral {visc}");
}

#[test]
fn spiky_gradient_matches_finite_differences() {
    let k = SmoothingKernels::new(H);
    for i in 1..20 {
        let r = H * i as f32 / 20.0;
        let e = 1e-3 * H;
        let fd = (k.spiky(r + e) - k.spiky(r - e)) / (2.0 * e);
        let an = k.spiky_dr(r);
        assert!(
            (fd - an).abs() <= 2e-3 * an.abs().max(k.spiky_grad * H * H * 1e-3),
            "r {r}: fd {fd} analytic {an}"
        );
    }
}

#[test]
fn viscosity_laplacian_matches_finite_differences() {
    let k = SmoothingKernels::new(H);
    // lap W = W'' + 2 W' / r for a radial function, by central differences in f64 of f32 W.
    // f32 evaluation noise of W over e^2 limits how small e can be.
    for i in 4..19 {
        let r = (H * i as f32 / 20.0) as f64;
        let e = 5e-3 * H as f64;
        let w = |x: f64| k.visc(x as f32) as f64;
        let d1 = (w(r + e) - w(r - e)) / (2.0 * e);
        let d2 = (w(r + e) - 2.0 * w(r) + w(r - e)) / (e * e);
        let fd = d2 + 2.0 * d1 / r;
        let an = k.visc_lap(r as f32) as f64;
        assert!(
            (fd - an).abs() < 2e-2 * k.visc_lap as f64 * H as f64,
            "r {r}: fd {fd} analytic {an}"
        );
    }
}

#[test]
fn kernels_have_compact_support() {
    let k = SmoothingKernels::new(H);
    for r in [H, H * (1.0 + 1e-4), 1.5 * H, 10.0 * H] {
        assert_eq!(k.poly6(r * r), 0.0, "poly6 at {r}");
        assert_eq!(k.spiky(r), 0.0, "spiky at {r}");
        assert_eq!(k.spiky_dr(r), 0.0, "spiky' at {r}");
        assert_eq!(k.visc(r), 0.0, "visc at {r}");
        assert_eq!(k.visc_lap(r), 0.0, "visc lap at {r}");
    }
    let r = H * (1.0 - 1e-2);
    assert!(k.poly6(r * r) > 0.0 && k.spiky(r) > 0.0 && k.visc(r) > 0.0);
}

#[test]
fn wall_density_fraction_is_the_half_space_integral() {
    let k = SmoothingKernels::new(H);
    assert!((walls::density_fraction(0.0, H) - 0.5).abs() < 1e-5);
    assert_eq!(walls::density_fraction(H, H), 0.0);
    for i in 0..10 {
        let d = H * i as f32 / 10.0;
        // Independent check: slab integral int_d^h dz int_0^sqrt(h^2-z^2) 2 pi rho W dr.
        let n = 400;
        let mut sum = 0.0f64;
        let dz = (H - d) as f64 / n as f64;
        for a in 0..n {
            let z = d as f64 + (a as f64 + 0.5) * dz;
            let rmax = ((H as f64).powi(2) - z * z).max(0.0).sqrt();
            let drho = rmax / n as f64;
            for b in 0..n {
                let rho = (b as f64 + 0.5) * drho;
                sum += 2.0 * PI * rho * k.poly6((rho * rho + z * z) as f32) as f64 * drho * dz;
            }
        }
        let phi = walls::density_fraction(d, H) as f64;
        assert!(
            (phi - sum).abs() < 2e-4,
            "d {d}: closed form {phi}, numeric {sum}"
        );
        let e = 1e-3 * H;
        let slope = (walls::density_fraction(d + e, H)
            - walls::density_fraction((d - e).max(0.0), H))
            / (d + e - (d - e).max(0.0));
        let an = -walls::density_fraction_slope(d, H);
        assert!(
            (slope - an).abs() < 2e-2 / H,
            "d {d}: slope fd {slope}, analytic {an}"
        );
        // Behind the plane: held at the plane's values.
        assert_eq!(
            walls::density_fraction(-d, H),
            walls::density_fraction(0.0, H)
        );
        assert_eq!(
            walls::density_fraction_slope(-d, H),
            walls::density_fraction_slope(0.0, H)
        );
    }
}

#[test]
fn boundary_terms_begin_the_shift_in_front_of_the_face() {
    // Under PBF the boundary's virtual fluid begins boundary_shift spacings in front of the
    // face; under WCSPH at the face.
    let mut r = common::rng("boundary_terms_begin_the_shift_in_front_of_the_face");
    let shift = r.random_range(0.0..0.5);
    let p = FluidParams {
        solver: Solver::Pbf(PbfParams {
            boundary_shift: shift,
            ..Default::default()
        }),
        ..Default::default()
    };
    let w = FluidParams {
        solver: Solver::Wcsph,
        ..p
    };
    assert_eq!(p.boundary_shift(), shift * p.spacing);
    assert_eq!(w.boundary_shift(), 0.0);
    for _ in 0..100 {
        let d = r.random_range(-0.5 * p.h..1.2 * p.h);
        let want = walls::density_fraction(d - shift * p.spacing, p.h);
        assert_eq!(walls::boundary_fraction(d, &p), want);
        assert_eq!(
            walls::boundary_fraction(d, &w),
            walls::density_fraction(d, p.h)
        );
        assert_eq!(
            walls::boundary_slope(d, &p),
            walls::density_fraction_slope(d - shift * p.spacing, p.h)
        );
    }
    // Half the kernel at the shifted plane and between it and the face; less beyond it.
    assert!((walls::boundary_fraction(shift * p.spacing, &p) - 0.5).abs() < 1e-5);
    assert!((walls::boundary_fraction(0.0, &p) - 0.5).abs() < 1e-5);
    assert!(walls::boundary_fraction(shift * p.spacing + 0.1 * p.h, &p) < 0.5);
}
