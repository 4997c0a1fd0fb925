//! The steady stretches of a leg: where its coarse solution holds the rates α̇, μ̇ near zero
//! and the throttle near constant (a cruise), the real mesh's intervals are merged up to three
//! into one, since a polynomial of the same degree follows a steady flight over a longer
//! time; the manoeuvres keep the mesh they had (decision 0029).

use super::*;

/// A stretch of a leg is steady where its coarse solution keeps α̇ and μ̇ within this share
/// of their bounds and the throttle within this share of its range of constant, at every
/// coarse node of an interval; there the real mesh's intervals are merged (`STEADY_MERGE`)
/// (`LegOptions::merge_steady`, decision 0029).
pub const STEADY_SHARE: f64 = 0.05;

/// Intervals of a steady stretch merged into one at most: on the 7 × 34 mission three
/// solved its legs in 13.2 s summed against 13.96 s with pairs, the same t_f to 0.005 % and the
/// same worst end error; four gained nothing more (decision 0029).
pub const STEADY_MERGE: usize = 3;

/// Where a leg's coarse solution flies steadily (`STEADY_SHARE`): each coarse interval's
/// span as fractions of its t_f, and whether it is steady.
pub(super) struct Steady {
    spans: Vec<(f64, f64, bool)>,
}

impl Steady {
    /// The coarse solution's steady intervals; none when its t_f is not a positive number,
    /// and an interval with a control that is not a number is not steady.
    pub(super) fn of(leg: &AircraftLeg, coarse: &GpmSolution) -> Steady {
        if !(coarse.t_f.is_finite() && coarse.t_f > 0.0) {
            return Steady { spans: Vec::new() };
        }
        let ub = leg.control_bounds();
        let within = |v: f64, b: Bound| v.abs() <= STEADY_SHARE * b.hi.abs().min(b.lo.abs());
        let spans = coarse
            .intervals
            .iter()
            .map(|iv| {
                let rates =
                    iv.u.iter()
                        .all(|u| within(u[0], ub[0]) && within(u[1], ub[1]));
                let (lo, hi) =
                    iv.u.iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), u| {
                            (a.min(u[2]), b.max(u[2]))
                        });
                let throttle = hi - lo <= STEADY_SHARE * (ub[2].hi - ub[2].lo);
                let numbers = !iv.u.is_empty() && iv.u.iter().all(|u| u[2].is_finite());
                (
                    iv.t0 / coarse.t_f,
                    iv.t1 / coarse.t_f,
                    rates && throttle && numbers,
                )
            })
            .collect();
        Steady { spans }
    }

    /// `mesh` with up to `STEADY_MERGE` consecutive intervals that lie wholly in steady
    /// coarse intervals merged into one (the same mesh where there are none). A stretch no
    /// coarse interval covers is not steady.
    pub(super) fn merge(&self, mesh: Mesh) -> Mesh {
        let steady = |a: f64, b: f64| {
            let mut over = self.spans.iter().filter(|s| s.1 > a && s.0 < b).peekable();
            over.peek().is_some() && over.all(|s| s.2)
        };
        let k = mesh.intervals();
        let (mut fractions, mut points) = (Vec::with_capacity(k), Vec::with_capacity(k));
        let (mut at, mut i) = (0.0, 0);
        while i < k {
            let (mut f, mut taken) = (mesh.fractions[i], 1);
            while taken < STEADY_MERGE
                && i + 1 < k
                && mesh.points[i] == mesh.points[i + 1]
                && steady(at, at + f + mesh.fractions[i + 1])
            {
                f += mesh.fractions[i + 1];
                (i, taken) = (i + 1, taken + 1);
            }
            fractions.push(f);
            points.push(mesh.points[i]);
            at += f;
            i += 1;
        }
        Mesh { fractions, points }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn steady(spans: &[(f64, f64, bool)]) -> Steady {
        Steady {
            spans: spans.to_vec(),
        }
    }

    #[test]
    fn intervals_merge_only_inside_steady_stretches() {
        let st = steady(&[(0.0, 0.25, false), (0.25, 0.75, true), (0.75, 1.0, false)]);
        let in_twelfths = |m: &Mesh| -> Vec<f64> { m.fractions.iter().map(|f| f * 12.0).collect() };
        // Twelfths: the six in the steady half become two of three each.
        let m = st.merge(Mesh::uniform(12, 5));
        let f = in_twelfths(&m);
        assert_eq!(f.len(), 8, "{f:?}");
        for (got, want) in f.iter().zip([1.0, 1.0, 1.0, 3.0, 3.0, 1.0, 1.0, 1.0]) {
            assert!((got - want).abs() < 1e-12, "{f:?}");
        }
        assert!((m.fractions.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(m.points.iter().all(|&p| p == 5));
        // Eighths: three merged, the fourth left alone next to the unsteady end.
        let m = st.merge(Mesh::uniform(8, 5));
        let f: Vec<f64> = m.fractions.iter().map(|f| f * 8.0).collect();
        assert_eq!(f.len(), 6, "{f:?}");
        for (got, want) in f.iter().zip([1.0, 1.0, 3.0, 1.0, 1.0, 1.0]) {
            assert!((got - want).abs() < 1e-12, "{f:?}");
        }
        // Intervals that reach into an unsteady one stay apart: sixths straddle 0.25.
        let m = st.merge(Mesh::uniform(6, 5));
        assert_eq!(m.intervals(), 5, "{:?}", m.fractions);
        // Nothing steady, or nothing known: the same mesh.
        let none = steady(&[(0.0, 0.5, false), (0.5, 1.0, false)]);
        assert_eq!(none.merge(Mesh::uniform(7, 5)), Mesh::uniform(7, 5));
        assert_eq!(steady(&[]).merge(Mesh::uniform(7, 5)), Mesh::uniform(7, 5));
    }
}
