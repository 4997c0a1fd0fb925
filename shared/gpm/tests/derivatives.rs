//! The exact Jacobian of the transcription against central finite differences of the
//! residuals, at random points (proptest).

use proptest::prelude::*;
use uavmp_gpm::transcription::Transcription;
use uavmp_gpm::{Bound, Mesh, OcpProblem, Scalar};

#[allow(clippy::needless_range_loop)]
mod derivatives_common {
    include!("common/derivatives_check.rs");
}
use derivatives_common::{check_jacobian, check_node_hessian};

/// A small problem whose dynamics touch every state and control nonlinearly.
struct Toy;
impl OcpProblem for Toy {
    fn n_states(&self) -> usize {
        3
    }
    fn n_controls(&self) -> usize {
        2
    }
    fn n_path(&self) -> usize {
        1
    }
    fn dynamics<S: Scalar>(&self, x: &[S], u: &[S], dx: &mut [S]) {
        dx[0] = x[2] * u[0].sin();
        dx[1] = -(x[2] * u[0].cos()) + x[0] * x[1];
        dx[2] = u[1] * u[1] - x[1].exp() * 0.1;
    }
    fn path<S: Scalar>(&self, x: &[S], u: &[S], g: &mut [S]) {
        g[0] = x[0] * x[0] + x[1] * x[1] - u[1] * 0.5 - 1.0;
    }
    fn state_bounds(&self) -> Vec<Bound> {
        vec![Bound::FREE; 3]
    }
    fn control_bounds(&self) -> Vec<Bound> {
        vec![Bound::FREE; 2]
    }
    fn tf_bound(&self) -> Bound {
        Bound::new(0.1, 10.0)
    }
    fn initial_state(&self) -> Vec<Option<f64>> {
        vec![Some(0.0), None, None]
    }
    fn final_state(&self) -> Vec<Option<f64>> {
        vec![None; 3]
    }
    fn state_scale(&self) -> Vec<f64> {
        vec![2.0, 1.0, 0.5]
    }
    fn time_scale(&self) -> f64 {
        3.0
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, rng_seed: proptest::test_runner::RngSeed::Fixed(20261217), ..ProptestConfig::default() })]
    #[test]
    fn toy_jacobian_matches_finite_differences(vals in prop::collection::vec(-1.5f64..1.5, 64)) {
        let mesh = Mesh::uniform(2, 3);
        let tr = Transcription::new(&Toy, &mesh);
        let mut z: Vec<f64> = (0..tr.lay.nvar).map(|i| vals[i % vals.len()] + 0.01 * i as f64).collect();
        let t = tr.lay.t;
        z[t] = 1.0 + vals[0].abs();
        check_jacobian(&tr, &z).map_err(TestCaseError::fail)?;
        check_node_hessian(&tr, &z).map_err(TestCaseError::fail)?;
    }
}
