//! The vertical profile (known answers, monotone solve, end conditions) and the B-spline
//! basis (partition of unity, derivatives against finite differences).

use nalgebra::Point2;
use uavmp_paths::bspline::{CubicBasis, Spline2};
use uavmp_paths::vertical::{VerticalError, VerticalProfile};

const RV: f64 = 4000.0;
const GMAX: f64 = std::f64::consts::FRAC_PI_3;

#[test]
fn level_flight_is_flat() {
    let p = VerticalProfile::solve(30_000.0, 4000.0, 0.0, 4000.0, 0.0, RV, GMAX).unwrap();
    assert!(p.gamma_m.abs() < 1e-12);
    assert!((p.length_3d() - 30_000.0).abs() < 1e-6);
}

#[test]
fn climbs_and_descents_meet_both_ends() {
    for &(l, h0, g0, h1, g1) in &[
        (30_000.0, 4000.0, 0.0, 5000.0, 0.0),
        (30_000.0, 5000.0, 0.0, 3000.0, 0.0),
        (20_000.0, 4000.0, 0.1, 4000.0, -0.1),
        (25_000.0, 3000.0, -0.2, 6000.0, 0.3),
        (8_000.0, 3000.0, 0.0, 6000.0, 0.0),
    ] {
        let p = VerticalProfile::solve(l, h0, g0, h1, g1, RV, GMAX).unwrap();
        let (h_end, g_end) = p.at(l);
        assert!((h_end - h1).abs() < 1e-6, "{h_end} vs {h1}");
        assert!((g_end - g1).abs() < 1e-9);
        let (h_start, g_start) = p.at(0.0);
        assert!((h_start - h0).abs() < 1e-9 && (g_start - g0).abs() < 1e-12);
        assert!(p.gamma_m.abs() <= GMAX + 1e-12);
        // 3D length against a fine numerical integration of ds / cos γ.
        let n = 200_000;
        let num: f64 = (0..n)
            .map(|k| l / n as f64 / p.at((k as f64 + 0.5) * l / n as f64).1.cos())
            .sum();
        assert!(
            (num - p.length_3d()).abs() < 1e-3,
            "{num} vs {}",
            p.length_3d()
        );
        // Minimum altitude against sampling.
        let sampled = (0..=2000)
            .map(|k| p.at(l * k as f64 / 2000.0).0)
            .fold(f64::INFINITY, f64::min);
        assert!(p.min_altitude() <= sampled + 1e-9 && p.min_altitude() > sampled - 1.0);
    }
}

#[test]
fn too_steep_asks_for_more_length() {
    let e = VerticalProfile::solve(3000.0, 2500.0, 0.0, 9000.0, 0.0, RV, GMAX).unwrap_err();
    let VerticalError::TooShort { min_length_h_m } = e;
    assert!(min_length_h_m > 3000.0);
    let p = VerticalProfile::solve(min_length_h_m, 2500.0, 0.0, 9000.0, 0.0, RV, GMAX).unwrap();
    assert!((p.at(min_length_h_m).0 - 9000.0).abs() < 1e-3);
}

#[test]
fn cubic_basis_is_a_partition_of_unity_with_correct_derivatives() {
    let b = CubicBasis::new(7);
    let h = 1e-6;
    for k in 0..=700 {
        let u = 7.0 * k as f64 / 700.0;
        let at = b.at(u);
        assert!((at.n.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(at.d1.iter().sum::<f64>().abs() < 1e-9);
        if u > 2.0 * h && u < 7.0 - 2.0 * h && (u - u.round()).abs() > 1e-3 {
            let (lo, hi) = (b.at(u - h), b.at(u + h));
            for r in 0..4 {
                let w = |x: &uavmp_paths::bspline::BasisAt, j: usize| {
                    let idx = at.first + j;
                    if idx >= x.first && idx < x.first + 4 {
                        (x.n[idx - x.first], x.d1[idx - x.first])
                    } else {
                        (0.0, 0.0)
                    }
                };
                let fd1 = (w(&hi, r).0 - w(&lo, r).0) / (2.0 * h);
                let fd2 = (w(&hi, r).1 - w(&lo, r).1) / (2.0 * h);
                assert!(
                    (fd1 - at.d1[r]).abs() < 1e-6,
                    "d1 at {u}: {fd1} vs {}",
                    at.d1[r]
                );
                assert!(
                    (fd2 - at.d2[r]).abs() < 1e-5,
                    "d2 at {u}: {fd2} vs {}",
                    at.d2[r]
                );
            }
        }
    }
}

#[test]
fn spline_arc_length_table_inverts() {
    let s = Spline2::new(
        [
            [0.0, 0.0],
            [1000.0, 0.0],
            [3000.0, 2000.0],
            [6000.0, 1000.0],
            [8000.0, 5000.0],
            [9000.0, 9000.0],
        ]
        .map(Point2::from)
        .to_vec(),
    );
    let l = s.length();
    // Polyline of a fine parameter sampling approaches the length from below.
    let n = 100_000;
    let poly: f64 = (0..n)
        .map(|k| {
            let (a, _, _) = s.eval(3.0 * k as f64 / n as f64);
            let (b, _, _) = s.eval(3.0 * (k + 1) as f64 / n as f64);
            (a[0] - b[0]).hypot(a[1] - b[1])
        })
        .sum();
    assert!((poly - l).abs() < 1e-3 && poly <= l + 1e-9, "{poly} vs {l}");
    for k in 0..=50 {
        let target = l * k as f64 / 50.0;
        let u = s.u_at(target);
        assert!(
            (s.s_at(u) - target).abs() < 1e-6,
            "{} vs {target}",
            s.s_at(u)
        );
    }
}
