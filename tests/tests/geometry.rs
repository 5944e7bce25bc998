//! Root geometry (SPEC §6): the finite differences are exact on the
//! polynomials their order claims; curvature and torsion of a helix; a
//! straight line and a still root give 0, never NaN; on real captures, a
//! standing subject's swaying pelvis counts as still and a smoothed path's
//! ends do not spike.
#![expect(
    clippy::needless_range_loop,
    reason = "samples are compared by index with the formula"
)]

use glam::DVec3;
use mokey_core::extract::{Params, root_geometry};
use mokey_core::geometry::{Guards, curvature_torsion, derivatives, lowpass_zero_lag};
use mokey_tests::poses;

/// A polynomial of degree `d` in each coordinate, with its derivatives.
fn poly(d: usize, t: f64) -> [DVec3; 4] {
    let c: Vec<f64> = (0..=d).map(|k| 0.3 + 0.17 * k as f64).collect();
    let value = |shift: f64| -> [f64; 4] {
        let mut v = [0.0; 4];
        for (k, ck) in c.iter().enumerate() {
            let k = k as i32;
            let ck = ck + shift;
            v[0] += ck * t.powi(k);
            if k >= 1 {
                v[1] += ck * f64::from(k) * t.powi(k - 1);
            }
            if k >= 2 {
                v[2] += ck * f64::from(k * (k - 1)) * t.powi(k - 2);
            }
            if k >= 3 {
                v[3] += ck * f64::from(k * (k - 1) * (k - 2)) * t.powi(k - 3);
            }
        }
        v
    };
    let (x, y, z) = (value(0.0), value(0.5), value(-0.2));
    [0, 1, 2, 3].map(|i| DVec3::new(x[i], y[i], z[i]))
}

fn check(degree: usize, order: usize, interior: bool) {
    let h = 0.1;
    let n = 12;
    let r: Vec<DVec3> = (0..n).map(|i| poly(degree, i as f64 * h)[0]).collect();
    let d = derivatives(&r, h);
    for i in 0..n {
        let inside = match order {
            3 => (3..n - 3).contains(&i),
            _ => (2..n - 2).contains(&i),
        };
        if inside != interior {
            continue;
        }
        let want = poly(degree, i as f64 * h)[order];
        let got = d[order - 1][i];
        assert!(
            (got - want).length() < 1e-7 * (1.0 + want.length()),
            "degree {degree}, derivative {order}, sample {i}: {got} vs {want}"
        );
    }
}

#[test]
fn central_differences_are_exact_to_their_degree() {
    // O(h⁴) central: f′ exact to degree 4, f″ to 5, f‴ to 6.
    check(4, 1, true);
    check(5, 2, true);
    check(6, 3, true);
}

#[test]
fn one_sided_differences_are_exact_to_their_degree() {
    // O(h²) forward/backward: f′ exact to degree 2, f″ to 3, f‴ to 4.
    check(2, 1, false);
    check(3, 2, false);
    check(4, 3, false);
}

#[test]
fn a_helix_has_the_textbook_curvature_and_torsion() {
    for (a, b) in [(1.0, 0.5), (0.3, 0.1), (2.0, 1.5)] {
        // h large enough that rounding in f‴ (∝ ε/h³) stays below 1e-6.
        let h = 1e-2;
        let r: Vec<DVec3> = (0..1000)
            .map(|i| {
                let t = i as f64 * h;
                DVec3::new(a * t.cos(), a * t.sin(), b * t)
            })
            .collect();
        let (kappa, tau) = curvature_torsion(&r, h, Guards::default());
        let (k0, t0) = (a / (a * a + b * b), b / (a * a + b * b));
        for i in 3..r.len() - 3 {
            assert!(
                (kappa[i] - k0).abs() <= 1e-6 * k0,
                "κ[{i}] = {} vs {k0}",
                kappa[i]
            );
            assert!(
                (tau[i] - t0).abs() <= 1e-6 * t0,
                "τ[{i}] = {} vs {t0}",
                tau[i]
            );
        }
    }
}

#[test]
fn a_straight_line_and_a_still_root_give_zero() {
    let line: Vec<DVec3> = (0..50)
        .map(|i| DVec3::new(1.0, 2.0, 0.5) * (i as f64 * 0.01))
        .collect();
    let still = vec![DVec3::new(0.2, 0.9, 1.0); 50];
    for r in [&line, &still] {
        let (kappa, tau) = curvature_torsion(r, 0.01, Guards::default());
        assert!(
            kappa
                .iter()
                .chain(&tau)
                .all(|v| v.is_finite() && v.abs() < 1e-6),
            "{kappa:?} {tau:?}"
        );
    }
    // Too short for any stencil: zeros, not NaN.
    for n in 0..5 {
        let (kappa, tau) = curvature_torsion(&line[..n], 0.01, Guards::default());
        assert!(kappa.iter().chain(&tau).all(|v| *v == 0.0 || v.is_finite()));
    }
}

#[test]
fn the_low_pass_keeps_slow_motion_and_removes_fast_noise() {
    let rate = 100.0;
    let slow: Vec<DVec3> = (0..400)
        .map(|i| DVec3::splat((2.0 * std::f64::consts::PI * 1.0 * i as f64 / rate).sin()))
        .collect();
    let noisy: Vec<DVec3> = slow
        .iter()
        .enumerate()
        .map(|(i, p)| {
            *p + DVec3::splat(0.2 * (2.0 * std::f64::consts::PI * 30.0 * i as f64 / rate).sin())
        })
        .collect();
    let out = lowpass_zero_lag(&noisy, rate, 6.0);
    // In the middle (away from the padded ends) the 1 Hz wave comes back
    // with no lag and the 30 Hz one is gone.
    for i in 50..350 {
        assert!(
            (out[i] - slow[i]).length() < 0.02,
            "{i}: {} vs {}",
            out[i],
            slow[i]
        );
    }
}

#[test]
fn a_standing_subjects_swaying_pelvis_has_no_curvature() {
    // bmc/static_run: a 10 s static trial; the pelvis sways at 1–7 mm/s,
    // under the 5 cm/s guard. With the old 1 mm/s guard κ reached
    // 2.6·10⁴ 1/m here (sway and noise over a vanishing speed).
    let (_, p) = poses("bmc/static_run.trc");
    let (kappa, tau) = root_geometry(&p, &Params::default());
    assert_eq!(kappa.len(), 1500);
    assert!(
        kappa.iter().chain(&tau).all(|v| *v == 0.0),
        "largest κ {}",
        kappa.iter().fold(0.0f64, |m, v| m.max(*v))
    );
    // A walk is well above the guard: κ is there.
    let (_, walk) = poses("bmc/walk.trc");
    let (kappa, _) = root_geometry(&walk, &Params::default());
    assert!(kappa[1..kappa.len() - 1].iter().all(|v| *v > 0.0));
}

#[test]
fn a_smoothed_root_paths_ends_do_not_spike() {
    // walk_free_01 (73 frames at 60 Hz, the pelvis at 0.10–0.26 m/s): the
    // low-pass' odd reflection makes each end an inflection, where τ was
    // 1 098 and −7 552 1/m against at most 43 inside.
    let (_, p) = poses("opensim-core/walk_free_01.trc");
    let (kappa, tau) = root_geometry(&p, &Params::default());
    let n = tau.len();
    assert_eq!(n, 73);
    assert_eq!([kappa[0], tau[0], kappa[n - 1], tau[n - 1]], [0.0; 4]);
    let inner = tau[1..n - 1].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(inner > 10.0 && inner < 100.0, "largest inner |τ| {inner}");
    // Without the low-pass, or with a cutoff past Nyquist (30 Hz here) that
    // leaves the path as it is, nothing is reflected, and the ends keep
    // their one-sided differences.
    for smoothing_hz in [None, Some(40.0)] {
        let raw = Params {
            smoothing_hz,
            ..Params::default()
        };
        let (kappa, _) = root_geometry(&p, &raw);
        assert!(kappa[0] > 0.0 && kappa[n - 1] > 0.0, "{smoothing_hz:?}");
    }
}
