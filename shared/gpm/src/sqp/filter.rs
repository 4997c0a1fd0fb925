//! The line search's pieces: the filter of (violation, objective) pairs and the
//! multipliers that move with the accepted step.

use super::Iterate;

/// Filter of (θ, φ) pairs already margined; a trial must beat every entry in θ or in φ.
pub(super) struct Filter {
    pub(super) entries: Vec<(f64, f64)>,
}

impl Filter {
    pub(super) fn acceptable(&self, th: f64, ph: f64) -> bool {
        self.entries.iter().all(|&(a, b)| th < a || ph < b)
    }
    pub(super) fn add(&mut self, th: f64, ph: f64) {
        self.entries.retain(|&(a, b)| !(a >= th && b >= ph));
        self.entries.push((th, ph));
    }
}

/// Multipliers move with the step: λ ← λ + α(λ_QP − λ).
pub(super) fn take_duals(
    it: &mut Iterate,
    zq: &[f64],
    path_rows: &[usize],
    m_eq: usize,
    alpha: f64,
) {
    for (i, y) in it.y.iter_mut().enumerate() {
        *y += alpha * (zq[i] - *y);
    }
    let mut newzp = vec![0.0; it.zp.len()];
    for (pr, &gi) in path_rows.iter().enumerate() {
        newzp[gi] = zq[m_eq + pr];
    }
    for (a, b) in it.zp.iter_mut().zip(newzp) {
        *a += alpha * (b - *a);
    }
}
