//! The SQP's settings: every knob of the recipe of docs/prototype-notes.md, with its
//! defaults.

/// Knobs of the SQP; the defaults are the recipe of docs/prototype-notes.md.
#[derive(Debug, Clone)]
pub struct SqpSettings {
    /// Cap on the number of QPs solved (elastic re-solves included).
    pub max_qps: usize,
    /// Convergence: max-norm of the scaled constraint violation.
    pub violation_tol: f64,
    /// Convergence: |Δt_f| ≤ step_tol·t_f and |∇φᵀΔ| ≤ step_tol·max(1, |φ|).
    pub step_tol: f64,
    /// |Δt_f| ≤ tf_trust·t_f per QP.
    pub tf_trust: f64,
    /// Negative eigenvalues of a node block are raised to clip_rel·max|λ|.
    pub hessian_clip_rel: f64,
    /// Replace negative eigenvalues by |λ| instead of clipping them.
    pub mirror_negative_curvature: bool,
    /// Added to the whole Hessian diagonal after clipping.
    pub hessian_reg: f64,
    /// ℓ1 penalty on the elastic slacks.
    pub elastic_penalty: f64,
    /// Clarabel's gap and feasibility tolerances.
    pub qp_tol: f64,
    /// Clarabel's Ruiz equilibration. Off by default: the transcription is already scaled
    /// (problem scales), and on the aircraft legs equilibration cost ~25 % more
    /// interior-point iterations and caused the numerical retries.
    pub qp_equilibrate: bool,
    /// Build the Clarabel problem once and only update its data while the sparsity
    /// pattern stays the same.
    pub reuse_qp: bool,
    /// Spend the first QP on multiplier estimates only (its step is discarded).
    pub multiplier_start: bool,
    /// Take those first multipliers from one least-squares KKT solve (equality rows only)
    /// instead of a Clarabel QP. Off: on the article legs it saved ~15 % of the interior-point
    /// iterations but led T5→T4 into a local optimum 0.1 s worse.
    pub least_squares_multiplier_start: bool,
    /// ε_i of [`Transcription::set_control_penalty`] per control (empty: none).
    pub control_penalty: Vec<f64>,
    /// Solve each QP first by the dual active-set method warm-started from the previous QP's
    /// active set (src/active_set.rs; accepted only if it solves the full QP), falling back to
    /// Clarabel.
    pub active_set_qps: bool,
    /// The polynomials of the variables `OcpProblem::bounded_between_nodes` names are held
    /// within their bounds at the points between the nodes too
    /// (`transcription::between_points`); a row is added where the value lies within this
    /// fraction of the bound's range from the bound (+∞: every row; negative: none).
    pub between_margin: f64,
    /// Points per gap between support points where those rows are checked.
    pub between_per_gap: usize,
    pub verbose: bool,
}

impl Default for SqpSettings {
    fn default() -> Self {
        SqpSettings {
            max_qps: 150,
            violation_tol: 1e-6,
            step_tol: 1e-8,
            tf_trust: 0.2,
            hessian_clip_rel: 1e-8,
            mirror_negative_curvature: false,
            hessian_reg: 1e-6,
            elastic_penalty: 100.0,
            qp_tol: 1e-7,
            qp_equilibrate: false,
            reuse_qp: true,
            multiplier_start: true,
            least_squares_multiplier_start: false,
            control_penalty: Vec::new(),
            active_set_qps: true,
            between_margin: 0.25,
            between_per_gap: crate::transcription::BETWEEN_PER_GAP,
            verbose: false,
        }
    }
}
