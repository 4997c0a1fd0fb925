//! Clamped uniform cubic B-splines in the plane (the article's (12)–(13), Cox–de Boor):
//! basis values and first and second derivatives at a parameter, evaluation, and an
//! arc-length table so that a spline can be sampled by distance flown.

use nalgebra::{Point2, Vector2};

/// A clamped cubic B-spline basis with `spans` unit spans: knots
/// 0,0,0,0,1,…,spans−1,spans,spans,spans,spans and `spans + 3` control points.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicBasis {
    knots: Vec<f64>,
    spans: usize,
}

/// The four non-zero basis functions at a parameter: the index of the first control point
/// they weight, and their values, first and second derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BasisAt {
    pub first: usize,
    pub n: [f64; 4],
    pub d1: [f64; 4],
    pub d2: [f64; 4],
}

impl CubicBasis {
    pub fn new(spans: usize) -> Self {
        assert!(spans >= 1, "a spline needs at least one span");
        let mut knots = vec![0.0; 4];
        knots.extend((1..spans).map(|k| k as f64));
        knots.extend([spans as f64; 4]);
        CubicBasis { knots, spans }
    }

    pub fn spans(&self) -> usize {
        self.spans
    }

    pub fn n_control(&self) -> usize {
        self.spans + 3
    }

    /// Parameter domain [0, spans].
    pub fn domain(&self) -> f64 {
        self.spans as f64
    }

    #[inline]
    pub(crate) fn t(&self, i: usize) -> f64 {
        self.knots[i]
    }

    /// Basis at parameter `u` (clamped to the domain).
    pub fn at(&self, u: f64) -> BasisAt {
        let u = u.clamp(0.0, self.domain());
        // Knot span i with t_i ≤ u < t_{i+1}, i in 3..=spans+2.
        let i = ((u.floor() as usize) + 3).min(self.spans + 2);
        // b[k][r] = N_{i-k+r, k}(u) for degree k = 0..3.
        let mut b = [[0.0f64; 4]; 4];
        b[0][0] = 1.0;
        for k in 1..=3 {
            for r in 0..=k {
                let m = i + r - k; // function index
                let mut v = 0.0;
                // N_{m,k} = (u - t_m)/(t_{m+k} - t_m) N_{m,k-1} + (t_{m+k+1} - u)/(t_{m+k+1} - t_{m+1}) N_{m+1,k-1}
                if r >= 1 {
                    let den = self.t(m + k) - self.t(m);
                    if den > 0.0 {
                        v += (u - self.t(m)) / den * b[k - 1][r - 1];
                    }
                }
                if r < k {
                    let den = self.t(m + k + 1) - self.t(m + 1);
                    if den > 0.0 {
                        v += (self.t(m + k + 1) - u) / den * b[k - 1][r];
                    }
                }
                b[k][r] = v;
            }
        }
        // Lower-degree value N_{m,k} for any m (zero outside the span's support).
        let low = |k: usize, m: isize| -> f64 {
            let r = m - (i as isize - k as isize);
            if r < 0 || r > k as isize {
                0.0
            } else {
                b[k][r as usize]
            }
        };
        let coef = |p: f64, m: isize, off: usize| -> f64 {
            let m = m as usize;
            let den = self.t(m + off) - self.t(m);
            if den > 0.0 { p / den } else { 0.0 }
        };
        let mut out = BasisAt {
            first: i - 3,
            n: [0.0; 4],
            d1: [0.0; 4],
            d2: [0.0; 4],
        };
        for r in 0..4 {
            let m = (i - 3 + r) as isize;
            out.n[r] = b[3][r];
            // N'_{m,3} = 3/(t_{m+3}-t_m) N_{m,2} - 3/(t_{m+4}-t_{m+1}) N_{m+1,2}
            out.d1[r] = coef(3.0, m, 3) * low(2, m) - coef(3.0, m + 1, 3) * low(2, m + 1);
            // N'_{m,2} = 2/(t_{m+2}-t_m) N_{m,1} - 2/(t_{m+3}-t_{m+1}) N_{m+1,1}
            let d2 =
                |mm: isize| coef(2.0, mm, 2) * low(1, mm) - coef(2.0, mm + 1, 2) * low(1, mm + 1);
            out.d2[r] = coef(3.0, m, 3) * d2(m) - coef(3.0, m + 1, 3) * d2(m + 1);
        }
        out
    }
}

/// A planar cubic B-spline: basis plus control points.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline2 {
    pub basis: CubicBasis,
    pub control: Vec<Point2<f64>>,
    /// Cumulative arc length at parameters `u_table` (for sampling by distance).
    u_table: Vec<f64>,
    s_table: Vec<f64>,
}

/// Σ b_r d_{first+r}: the control points weighted by four basis values.
fn combine(b: &[f64; 4], first: usize, ctrl: &[Point2<f64>]) -> Vector2<f64> {
    let mut p = Vector2::zeros();
    for (w, d) in b.iter().zip(&ctrl[first..first + 4]) {
        p += d.coords * *w;
    }
    p
}

impl Spline2 {
    pub fn new(control: Vec<Point2<f64>>) -> Self {
        assert!(control.len() >= 4);
        let basis = CubicBasis::new(control.len() - 3);
        let mut s = Spline2 {
            basis,
            control,
            u_table: Vec::new(),
            s_table: Vec::new(),
        };
        s.build_table();
        s
    }

    /// Position, first and second derivative with respect to the parameter.
    pub fn eval(&self, u: f64) -> (Point2<f64>, Vector2<f64>, Vector2<f64>) {
        let b = self.basis.at(u);
        (
            Point2::from(combine(&b.n, b.first, &self.control)),
            combine(&b.d1, b.first, &self.control),
            combine(&b.d2, b.first, &self.control),
        )
    }

    /// Signed curvature (positive turning right, i.e. clockwise) at parameter `u`.
    pub fn curvature(&self, u: f64) -> f64 {
        let (_, d1, d2) = self.eval(u);
        let speed = d1.norm();
        -d1.perp(&d2) / (speed * speed * speed)
    }

    fn build_table(&mut self) {
        // Gauss–Legendre 5-point quadrature of |p'(u)| on 16 sub-intervals per span.
        const X: [f64; 5] = [
            -0.906_179_845_938_664,
            -0.538_469_310_105_683,
            0.0,
            0.538_469_310_105_683,
            0.906_179_845_938_664,
        ];
        const W: [f64; 5] = [
            0.236_926_885_056_189,
            0.478_628_670_499_366,
            0.568_888_888_888_889,
            0.478_628_670_499_366,
            0.236_926_885_056_189,
        ];
        let per_span = 16;
        let n = self.basis.spans() * per_span;
        let h = self.basis.domain() / n as f64;
        self.u_table = Vec::with_capacity(n + 1);
        self.s_table = Vec::with_capacity(n + 1);
        self.u_table.push(0.0);
        self.s_table.push(0.0);
        let mut s = 0.0;
        for k in 0..n {
            let a = k as f64 * h;
            for (x, w) in X.iter().zip(W) {
                let (_, d1, _) = self.eval(a + 0.5 * h * (x + 1.0));
                s += 0.5 * h * w * d1.norm();
            }
            self.u_table.push(a + h);
            self.s_table.push(s);
        }
    }

    pub fn length(&self) -> f64 {
        *self.s_table.last().unwrap_or(&0.0)
    }

    /// Parameter at arc length `s` (table lookup refined by Newton steps).
    pub fn u_at(&self, s: f64) -> f64 {
        let s = s.clamp(0.0, self.length());
        let k = self
            .s_table
            .partition_point(|&v| v < s)
            .clamp(1, self.s_table.len() - 1);
        let (s0, s1) = (self.s_table[k - 1], self.s_table[k]);
        let (u0, u1) = (self.u_table[k - 1], self.u_table[k]);
        let mut u = if s1 > s0 {
            u0 + (s - s0) / (s1 - s0) * (u1 - u0)
        } else {
            u0
        };
        // Two Newton steps on the local arc length, measured from the table point u0.
        for _ in 0..2 {
            let sl = s0 + self.segment_length(u0, u);
            let (_, d1, _) = self.eval(u);
            let sp = d1.norm();
            if sp > 0.0 {
                u = (u - (sl - s) / sp).clamp(u0, u1);
            }
        }
        u
    }

    /// Arc length from the start to parameter `u`.
    pub fn s_at(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, self.basis.domain());
        let k = self
            .u_table
            .partition_point(|&v| v <= u)
            .clamp(1, self.u_table.len() - 1)
            - 1;
        self.s_table[k] + self.segment_length(self.u_table[k], u)
    }

    /// An upper bound on |p'(u)| over the whole spline (hodograph control polygon).
    pub fn max_speed_bound(&self) -> f64 {
        // p' is a quadratic B-spline whose control points are 3(d_{i+1} − d_i)/Δ with
        // Δ = t_{i+4} − t_{i+1}; the curve lies in their convex hull.
        let mut m = 0.0f64;
        for i in 0..self.control.len() - 1 {
            let den = self.basis_knot(i + 4) - self.basis_knot(i + 1);
            if den > 0.0 {
                let d = nalgebra::distance(&self.control[i + 1], &self.control[i]);
                m = m.max(3.0 * d / den);
            }
        }
        m
    }

    fn basis_knot(&self, i: usize) -> f64 {
        self.basis.t(i)
    }

    fn segment_length(&self, a: f64, b: f64) -> f64 {
        const X: [f64; 3] = [-0.774_596_669_241_483, 0.0, 0.774_596_669_241_483];
        const W: [f64; 3] = [
            0.555_555_555_555_556,
            0.888_888_888_888_889,
            0.555_555_555_555_556,
        ];
        let h = b - a;
        X.iter()
            .zip(W)
            .map(|(x, w)| {
                let (_, d1, _) = self.eval(a + 0.5 * h * (x + 1.0));
                0.5 * h * w * d1.norm()
            })
            .sum()
    }
}
