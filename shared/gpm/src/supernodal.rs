//! Sparse LDLᵀ by supernodes for the interior point's Newton system (decision 0028).
//!
//! The matrix is symmetric and factorised without pivoting in a fill-reducing order fixed
//! for a solve, as QDLDL does; the order and the pattern of L come from QDLDL's symbolic
//! factorisation (AMD and the elimination tree). The numerical factorisation is ours:
//! columns of L with the same structure (fundamental supernodes; on the legs' matrices
//! about 60 % of the multiply-adds fall in supernodes 14–69 columns wide) are stored as one
//! dense column-major block, and a supernode is updated left-looking by each earlier one
//! whose rows reach it, with contiguous multiply-add loops instead of QDLDL's scatter of
//! one column at a time. The factorisation stops as soon as D has more positive or more
//! negative entries than the inertia the caller needs, which the inertia correction's
//! failed attempts otherwise paid for in full.

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};

const NONE: usize = usize::MAX;
const RELAX: (usize, usize, f64, f64) = (8, 32, 0.8, 0.1);

/// Why a numerical factorisation stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FactorError {
    /// More positive or more negative pivots than the inertia asked for.
    Inertia,
    /// A zero or non-finite pivot.
    Pivot,
}

/// The symbolic structure and the numerical factors of one pattern.
pub(crate) struct Supernodal {
    n: usize,
    /// Permuted index k → original index.
    perm: Vec<usize>,
    /// First column of each supernode, and n at the end.
    first: Vec<usize>,
    /// Supernode of each (permuted) column.
    snode: Vec<usize>,
    /// Each supernode's rows: its own columns, then the rows below them (ascending).
    rows_ptr: Vec<usize>,
    rows: Vec<usize>,
    /// Each supernode's dense block (column-major, rows × width) in `val`.
    val_ptr: Vec<usize>,
    val: Vec<f64>,
    /// Where each stored entry of the input's upper triangle goes in `val`.
    slot: Vec<usize>,
    d: Vec<f64>,
    /// Workspace: the current supernode's local row of each row, an update's block, and the
    /// lists of supernodes waiting to update a later one.
    map: Vec<usize>,
    tmp: Vec<f64>,
    head: Vec<usize>,
    link: Vec<usize>,
    next_row: Vec<usize>,
}

impl Supernodal {
    /// The structure of the symmetric matrix whose upper triangle has the CSC pattern
    /// (`colptr`, `rowval`), `dim` × `dim`. None when the pattern has no diagonal entry in
    /// some column (QDLDL's symbolic factorisation then refuses it).
    pub(crate) fn new(dim: usize, colptr: &[usize], rowval: &[usize]) -> Option<Supernodal> {
        let settings = QDLDLSettingsBuilder::default()
            .logical(true)
            .regularize_enable(false)
            .build()
            .ok()?;
        let ones = vec![1.0; rowval.len()];
        let csc = CscMatrix::new(dim, dim, colptr.to_vec(), rowval.to_vec(), ones);
        let f = QDLDLFactorisation::new(&csc, Some(settings)).ok()?;
        let (lp, li) = (&f.L.colptr, &f.L.rowval);
        let count = |j: usize| lp[j + 1] - lp[j];
        // Column j continues the supernode of j − 1 when j − 1's structure is {j} ∪ j's
        // (fundamental supernodes)…
        let mut fundamental = vec![0];
        for j in 1..dim {
            let continues = count(j - 1) == count(j) + 1 && li[lp[j - 1]] == j;
            if !continues {
                fundamental.push(j);
            }
        }
        fundamental.push(dim);
        // …and a supernode takes in the next one when that is its parent in the elimination
        // tree and the zeros this stores are few (relaxed supernodes: wider dense blocks for
        // a few multiply-adds with zero).
        let mut first = vec![0];
        let (mut zeros, mut width) = (0usize, fundamental[1]);
        for t in 1..fundamental.len() - 1 {
            let (t0, t1) = (fundamental[t], fundamental[t + 1]);
            let last = t0 - 1;
            let parent = if count(last) > 0 {
                li[lp[last]]
            } else {
                usize::MAX
            };
            let (wt, off) = (t1 - t0, count(last));
            // Merged, the current supernode's columns get the rows of t's columns and below.
            let len_t = wt + count(t1 - 1);
            let new_zeros = width * (len_t - off + 1) - width;
            let w = width + wt;
            let len = w + count(t1 - 1);
            let stored = w * len - w * (w - 1) / 2;
            let z = (zeros + new_zeros) as f64 / stored as f64;
            let merge =
                parent == t0 && (w <= RELAX.0 || (w <= RELAX.1 && z < RELAX.2) || z < RELAX.3);
            if merge {
                zeros += new_zeros;
                width = w;
            } else {
                first.push(t0);
                zeros = 0;
                width = wt;
            }
        }
        first.push(dim);
        let ns = first.len() - 1;
        let mut snode = vec![0; dim];
        let (mut rows_ptr, mut rows, mut val_ptr) = (vec![0], Vec::new(), vec![0]);
        for s in 0..ns {
            let (c0, c1) = (first[s], first[s + 1]);
            snode[c0..c1].fill(s);
            rows.extend(c0..c1);
            rows.extend_from_slice(&li[lp[c1 - 1]..lp[c1]]);
            rows_ptr.push(rows.len());
            let len = rows_ptr[s + 1] - rows_ptr[s];
            val_ptr.push(val_ptr[s] + len * (c1 - c0));
        }
        let mut iperm = vec![0; dim];
        for (k, &p) in f.perm.iter().enumerate() {
            iperm[p] = k;
        }
        let mut slot = Vec::with_capacity(rowval.len());
        for c in 0..dim {
            for &r in &rowval[colptr[c]..colptr[c + 1]] {
                let (pr, pc) = (iperm[r], iperm[c]);
                let (i, j) = (pr.max(pc), pr.min(pc));
                let s = snode[j];
                let srows = &rows[rows_ptr[s]..rows_ptr[s + 1]];
                let local = srows.binary_search(&i).ok()?;
                slot.push(val_ptr[s] + (j - first[s]) * srows.len() + local);
            }
        }
        Some(Supernodal {
            n: dim,
            perm: f.perm.clone(),
            snode,
            rows_ptr,
            rows,
            val: vec![0.0; val_ptr[ns]],
            val_ptr,
            first,
            slot,
            d: vec![0.0; dim],
            map: vec![0; dim],
            tmp: Vec::new(),
            head: vec![NONE; ns],
            link: vec![NONE; ns],
            next_row: vec![0; ns],
        })
    }

    /// The number of supernodes, the entries of L's blocks (the strictly lower part, zeros
    /// of the relaxed supernodes included), and the multiply–adds of one factorisation.
    pub(crate) fn sizes(&self) -> (usize, usize, usize) {
        let mut nnz = 0;
        let mut macs = 0;
        for s in 0..self.first.len() - 1 {
            let w = self.first[s + 1] - self.first[s];
            let len = self.rows_ptr[s + 1] - self.rows_ptr[s];
            for j in 0..w {
                let c = len - j - 1;
                nnz += c;
                macs += c * (c + 1) / 2;
            }
        }
        (self.first.len() - 1, nnz, macs)
    }

    /// The diagonal D of the last complete factorisation (permuted order).
    #[cfg(test)]
    pub(crate) fn d(&self) -> &[f64] {
        &self.d
    }

    /// Factorises the matrix whose upper triangle's stored entries (in the pattern's CSC
    /// order) are `values`, stopping as soon as D has more than `positive` positive or more
    /// than dim − `positive` negative entries.
    pub(crate) fn factor(&mut self, values: &[f64], positive: usize) -> Result<(), FactorError> {
        self.val.fill(0.0);
        for (&s, &v) in self.slot.iter().zip(values) {
            self.val[s] += v;
        }
        let ns = self.first.len() - 1;
        self.head.fill(NONE);
        let (mut pos, mut neg) = (0usize, 0usize);
        let negative = self.n - positive;
        for s in 0..ns {
            let (c0, c1) = (self.first[s], self.first[s + 1]);
            let (r0, r1) = (self.rows_ptr[s], self.rows_ptr[s + 1]);
            for (local, &r) in self.rows[r0..r1].iter().enumerate() {
                self.map[r] = local;
            }
            let mut k = self.head[s];
            while k != NONE {
                let next = self.link[k];
                self.update(s, k);
                k = next;
            }
            self.head[s] = NONE;
            let w = c1 - c0;
            let len = r1 - r0;
            let block = &mut self.val[self.val_ptr[s]..self.val_ptr[s + 1]];
            for j in 0..w {
                let dj = block[j * len + j];
                if !dj.is_finite() || dj == 0.0 {
                    return Err(FactorError::Pivot);
                }
                if dj > 0.0 {
                    pos += 1;
                } else {
                    neg += 1;
                }
                if pos > positive || neg > negative {
                    return Err(FactorError::Inertia);
                }
                self.d[c0 + j] = dj;
                let (done, rest) = block.split_at_mut((j + 1) * len);
                let col = &mut done[j * len..];
                for jj in j + 1..w {
                    let s = col[jj] / dj;
                    let target = &mut rest[(jj - j - 1) * len..(jj - j) * len];
                    for (t, &l) in target[jj..].iter_mut().zip(&col[jj..]) {
                        *t -= l * s;
                    }
                }
                let inv = 1.0 / dj;
                for l in &mut col[j + 1..] {
                    *l *= inv;
                }
            }
            if len > w {
                let t = self.snode[self.rows[r0 + w]];
                self.next_row[s] = w;
                self.link[s] = self.head[t];
                self.head[t] = s;
            }
        }
        Ok(())
    }

    /// Subtracts from supernode `s`'s block the update L_K D_K L_Kᵀ of the finished
    /// supernode `k` on the rows and columns they share, then files `k` under the next
    /// supernode its rows reach.
    fn update(&mut self, s: usize, k: usize) {
        let c1 = self.first[s + 1];
        let (kr0, kr1) = (self.rows_ptr[k], self.rows_ptr[k + 1]);
        let krows = &self.rows[kr0..kr1];
        let p = self.next_row[k];
        let mut q = p;
        while q < krows.len() && krows[q] < c1 {
            q += 1;
        }
        let (klen, kw) = (kr1 - kr0, self.first[k + 1] - self.first[k]);
        let m = klen - p;
        let ncols = q - p;
        let (c0, len) = (self.first[s], self.rows_ptr[s + 1] - self.rows_ptr[s]);
        let kd = &self.d[self.first[k]..self.first[k + 1]];
        let (kval, sval) = if self.val_ptr[k] < self.val_ptr[s] {
            let (a, b) = self.val.split_at_mut(self.val_ptr[s]);
            (&a[self.val_ptr[k]..self.val_ptr[k + 1]], b)
        } else {
            unreachable!("a supernode is updated only by earlier ones")
        };
        let sblock = &mut sval[..self.val_ptr[s + 1] - self.val_ptr[s]];
        let map = &self.map;
        // Column by column of the update: Σ_j L_K[·, j] d_j L_K[c, j] accumulated in `tmp`
        // (four columns of K per pass), then subtracted from the target's column.
        self.tmp.resize(m, 0.0);
        for c in 0..ncols {
            let n_c = m - c;
            let t = &mut self.tmp[..n_c];
            let col = |j: usize| &kval[j * klen + p + c..(j + 1) * klen];
            let (col0, s0) = (col(0), kval[p + c] * kd[0]);
            for (t, &l) in t.iter_mut().zip(col0) {
                *t = l * s0;
            }
            let mut j = 1;
            while j + 4 <= kw {
                let (a, b, e, f) = (col(j), col(j + 1), col(j + 2), col(j + 3));
                let s = [
                    a[0] * kd[j],
                    b[0] * kd[j + 1],
                    e[0] * kd[j + 2],
                    f[0] * kd[j + 3],
                ];
                for ((((t, &a), &b), &e), &f) in t.iter_mut().zip(a).zip(b).zip(e).zip(f) {
                    *t += a * s[0] + b * s[1] + e * s[2] + f * s[3];
                }
                j += 4;
            }
            for j in j..kw {
                let a = col(j);
                let s = a[0] * kd[j];
                for (t, &a) in t.iter_mut().zip(a) {
                    *t += a * s;
                }
            }
            let target = &mut sblock[(krows[p + c] - c0) * len..(krows[p + c] - c0 + 1) * len];
            let rows = &krows[p + c..];
            let (lo, hi) = (map[rows[0]], map[rows[n_c - 1]]);
            if hi - lo + 1 == n_c {
                // The rows are consecutive in the target too (the banded parts).
                for (x, &u) in target[lo..=hi].iter_mut().zip(t.iter()) {
                    *x -= u;
                }
            } else {
                for (r, &u) in rows.iter().zip(t.iter()) {
                    target[map[*r]] -= u;
                }
            }
        }
        if q < krows.len() {
            let t = self.snode[krows[q]];
            self.next_row[k] = q;
            self.link[k] = self.head[t];
            self.head[t] = k;
        }
    }

    /// Solves A x = b in place with the last complete factorisation.
    pub(crate) fn solve(&self, b: &mut [f64]) {
        let mut x: Vec<f64> = self.perm.iter().map(|&p| b[p]).collect();
        let ns = self.first.len() - 1;
        for s in 0..ns {
            let (c0, w) = (self.first[s], self.first[s + 1] - self.first[s]);
            let rows = &self.rows[self.rows_ptr[s]..self.rows_ptr[s + 1]];
            let len = rows.len();
            let block = &self.val[self.val_ptr[s]..self.val_ptr[s + 1]];
            for j in 0..w {
                let xj = x[c0 + j];
                if xj != 0.0 {
                    let col = &block[j * len..(j + 1) * len];
                    for (&r, &l) in rows[j + 1..].iter().zip(&col[j + 1..]) {
                        x[r] -= l * xj;
                    }
                }
            }
        }
        for (x, d) in x.iter_mut().zip(&self.d) {
            *x /= d;
        }
        for s in (0..ns).rev() {
            let (c0, w) = (self.first[s], self.first[s + 1] - self.first[s]);
            let rows = &self.rows[self.rows_ptr[s]..self.rows_ptr[s + 1]];
            let len = rows.len();
            let block = &self.val[self.val_ptr[s]..self.val_ptr[s + 1]];
            for j in (0..w).rev() {
                let col = &block[j * len..(j + 1) * len];
                let dot: f64 = rows[j + 1..]
                    .iter()
                    .zip(&col[j + 1..])
                    .map(|(&r, &l)| l * x[r])
                    .sum();
                x[c0 + j] -= dot;
            }
        }
        for (k, &p) in self.perm.iter().enumerate() {
            b[p] = x[k];
        }
    }
}

#[cfg(test)]
mod tests;
