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
/// Relaxed supernodes: a supernode takes in its parent when together they are at most
/// `RELAX.0` columns wide, or at most `RELAX.1` wide with under `RELAX.2` of the block's
/// entries zero, or of any width with under `RELAX.3` zero (scanned in decision 0028).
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
    /// Each supernode's rows: its own columns, then the rows below them (ascending).
    rows_ptr: Vec<usize>,
    rows: Vec<usize>,
    /// Each supernode's dense block (column-major, rows × width) in `val`.
    val_ptr: Vec<usize>,
    val: Vec<f64>,
    /// Where each stored entry of the input's upper triangle goes in `val`.
    slot: Vec<usize>,
    d: Vec<f64>,
    /// The updates of each supernode by earlier ones, in the order they are applied.
    updates_ptr: Vec<usize>,
    updates: Vec<Update>,
    /// For each update, the target's local row of each of the source's rows it reaches.
    local: Vec<u32>,
    /// An update's column and its columns' scalars (workspace).
    tmp: Vec<f64>,
    scales: Vec<f64>,
}

/// Supernode `source` updates a later one on its rows from position `p` on, of which those
/// before `q` are the target's columns; `local` is where their target rows start.
#[derive(Debug, Clone, Copy)]
struct Update {
    source: usize,
    p: usize,
    q: usize,
    local: usize,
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
            // Merged, each of the current supernode's columns gets, below the supernode's
            // columns, t's whole rows (its columns and the rows below them) instead of its
            // own `count(last)`.
            let wt = t1 - t0;
            let len_t = wt + count(t1 - 1);
            let new_zeros = width * (len_t - count(last));
            let w = width + wt;
            let len = width + len_t;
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
        let (updates_ptr, updates, local) = schedule(&first, &snode, &rows_ptr, &rows);
        Some(Supernodal {
            n: dim,
            perm: f.perm.clone(),
            rows_ptr,
            rows,
            val: vec![0.0; val_ptr[ns]],
            val_ptr,
            first,
            slot,
            d: vec![0.0; dim],
            updates_ptr,
            updates,
            local,
            tmp: Vec::new(),
            scales: Vec::new(),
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

    /// Where each stored entry of the pattern (in its CSC order) goes in the blocks that
    /// `factor_with` hands out.
    pub(crate) fn slots(&self) -> &[usize] {
        &self.slot
    }

    /// Factorises the matrix whose upper triangle's stored entries (in the pattern's CSC
    /// order) are `values`, stopping as soon as D has more than `positive` positive or more
    /// than dim − `positive` negative entries.
    #[cfg(test)]
    pub(crate) fn factor(&mut self, values: &[f64], positive: usize) -> Result<(), FactorError> {
        let slot = std::mem::take(&mut self.slot);
        let result = self.factor_with(
            |val| {
                for (&s, &v) in slot.iter().zip(values) {
                    val[s] += v;
                }
            },
            positive,
        );
        self.slot = slot;
        result
    }

    /// `factor` with the matrix written by `assemble` into the zeroed blocks, each entry
    /// added at its place in `slots()` (duplicates summed).
    pub(crate) fn factor_with(
        &mut self,
        assemble: impl FnOnce(&mut [f64]),
        positive: usize,
    ) -> Result<(), FactorError> {
        self.val.fill(0.0);
        assemble(&mut self.val);
        let ns = self.first.len() - 1;
        let (mut pos, mut neg) = (0usize, 0usize);
        let negative = self.n - positive;
        for s in 0..ns {
            let (c0, c1) = (self.first[s], self.first[s + 1]);
            let (r0, r1) = (self.rows_ptr[s], self.rows_ptr[s + 1]);
            for u in self.updates_ptr[s]..self.updates_ptr[s + 1] {
                self.update(s, self.updates[u]);
            }
            let w = c1 - c0;
            let len = r1 - r0;
            let block = &mut self.val[self.val_ptr[s]..self.val_ptr[s + 1]];
            // The supernode's own columns, left-looking: column j less its earlier
            // columns' products, then its pivot and its scaling.
            for j in 0..w {
                let (done, rest) = block.split_at_mut(j * len);
                let col = &mut rest[j..len];
                self.scales.clear();
                self.scales
                    .extend((0..j).map(|i| -done[i * len + j] * self.d[c0 + i]));
                add_columns(col, done, len, j, &self.scales);
                let dj = col[0];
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
                let inv = 1.0 / dj;
                for l in &mut col[1..] {
                    *l *= inv;
                }
            }
        }
        Ok(())
    }

    /// Subtracts from supernode `s`'s block the update L_K D_K L_Kᵀ of the finished
    /// supernode K on the rows and columns they share.
    fn update(&mut self, s: usize, u: Update) {
        let k = u.source;
        let (klen, kw) = (
            self.rows_ptr[k + 1] - self.rows_ptr[k],
            self.first[k + 1] - self.first[k],
        );
        let (p, m, ncols) = (u.p, klen - u.p, u.q - u.p);
        let len = self.rows_ptr[s + 1] - self.rows_ptr[s];
        let kd = &self.d[self.first[k]..self.first[k + 1]];
        let (before, after) = self.val.split_at_mut(self.val_ptr[s]);
        let kval = &before[self.val_ptr[k]..self.val_ptr[k + 1]];
        let sblock = &mut after[..self.val_ptr[s + 1] - self.val_ptr[s]];
        let local = &self.local[u.local..u.local + m];
        // Column by column of the update: Σ_j L_K[·, j] d_j L_K[c, j] accumulated in `tmp`
        // (four columns of K per pass), then subtracted from the target's column.
        for c in 0..ncols {
            let n_c = m - c;
            self.tmp.clear();
            self.tmp.resize(n_c, 0.0);
            let t = &mut self.tmp[..];
            self.scales.clear();
            self.scales
                .extend((0..kw).map(|j| kval[j * klen + p + c] * kd[j]));
            add_columns(t, kval, klen, p + c, &self.scales);
            let rows = &local[c..];
            let tc = rows[0] as usize;
            let target = &mut sblock[tc * len..(tc + 1) * len];
            let (lo, hi) = (rows[0] as usize, rows[n_c - 1] as usize);
            if hi - lo + 1 == n_c {
                // The rows are consecutive in the target too (the banded parts).
                for (x, &u) in target[lo..=hi].iter_mut().zip(t.iter()) {
                    *x -= u;
                }
            } else {
                for (&r, &u) in rows.iter().zip(t.iter()) {
                    target[r as usize] -= u;
                }
            }
        }
    }

    /// Solves A x = b in place with the last complete factorisation.
    pub(crate) fn solve(&self, b: &mut [f64]) {
        let mut x: Vec<f64> = self.perm.iter().map(|&p| b[p]).collect();
        let ns = self.first.len() - 1;
        // The rows below a supernode's columns, gathered or accumulated contiguously.
        let mut below = Vec::new();
        for s in 0..ns {
            let (c0, w, rows, block) = self.supernode(s);
            let len = rows.len();
            below.clear();
            below.resize(len - w, 0.0);
            for j in 0..w {
                let xj = x[c0 + j];
                let col = &block[j * len..(j + 1) * len];
                for (x, &l) in x[c0 + j + 1..c0 + w].iter_mut().zip(&col[j + 1..w]) {
                    *x -= l * xj;
                }
                for (y, &l) in below.iter_mut().zip(&col[w..]) {
                    *y += l * xj;
                }
            }
            for (&r, &y) in rows[w..].iter().zip(&below) {
                x[r] -= y;
            }
        }
        for (x, d) in x.iter_mut().zip(&self.d) {
            *x /= d;
        }
        for s in (0..ns).rev() {
            let (c0, w, rows, block) = self.supernode(s);
            let len = rows.len();
            below.clear();
            below.extend(rows[w..].iter().map(|&r| x[r]));
            for j in (0..w).rev() {
                let col = &block[j * len..(j + 1) * len];
                let own = dot(&x[c0 + j + 1..c0 + w], &col[j + 1..w]);
                x[c0 + j] -= own + dot(&below, &col[w..]);
            }
        }
        for (k, &p) in self.perm.iter().enumerate() {
            b[p] = x[k];
        }
    }

    /// Supernode `s`'s first column, width, rows and block.
    fn supernode(&self, s: usize) -> (usize, usize, &[usize], &[f64]) {
        (
            self.first[s],
            self.first[s + 1] - self.first[s],
            &self.rows[self.rows_ptr[s]..self.rows_ptr[s + 1]],
            &self.val[self.val_ptr[s]..self.val_ptr[s + 1]],
        )
    }
}

/// t += Σ_j s_j · block[j·stride + offset ..][..t.len()]: columns of a column-major block
/// times scalars, four columns per pass over t.
fn add_columns(t: &mut [f64], block: &[f64], stride: usize, offset: usize, s: &[f64]) {
    let n = t.len();
    let col = |j: usize| &block[j * stride + offset..j * stride + offset + n];
    let mut j = 0;
    while j + 4 <= s.len() {
        let (a, b, c, d) = (col(j), col(j + 1), col(j + 2), col(j + 3));
        let (sa, sb, sc, sd) = (s[j], s[j + 1], s[j + 2], s[j + 3]);
        for i in 0..n {
            t[i] += a[i] * sa + b[i] * sb + c[i] * sc + d[i] * sd;
        }
        j += 4;
    }
    for j in j..s.len() {
        let (a, sa) = (col(j), s[j]);
        for i in 0..n {
            t[i] += a[i] * sa;
        }
    }
}

/// a · b with four partial sums (one sum's chain of additions is what bounds a scalar dot
/// product's speed).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut s = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for i in 0..4 {
            s[i] += x[i] * y[i];
        }
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

/// Which earlier supernodes update each supernode, on which rows, in the order a
/// left-looking factorisation meets them (each finished supernode waits in the list of the
/// next supernode its rows reach); and the target's local row of each source row.
fn schedule(
    first: &[usize],
    snode: &[usize],
    rows_ptr: &[usize],
    rows: &[usize],
) -> (Vec<usize>, Vec<Update>, Vec<u32>) {
    let ns = first.len() - 1;
    let (mut head, mut link, mut next_row) = (vec![NONE; ns], vec![NONE; ns], vec![0; ns]);
    let mut map = vec![0u32; snode.len()];
    let (mut updates_ptr, mut updates, mut local) = (vec![0], Vec::new(), Vec::new());
    let file = |k: usize, q: usize, head: &mut [usize], link: &mut [usize], next: &mut [usize]| {
        let t = snode[rows[rows_ptr[k] + q]];
        next[k] = q;
        link[k] = head[t];
        head[t] = k;
    };
    for s in 0..ns {
        let srows = &rows[rows_ptr[s]..rows_ptr[s + 1]];
        for (i, &r) in srows.iter().enumerate() {
            map[r] = i as u32;
        }
        let mut k = head[s];
        while k != NONE {
            let next = link[k];
            let krows = &rows[rows_ptr[k]..rows_ptr[k + 1]];
            let p = next_row[k];
            let q = p + krows[p..].iter().take_while(|&&r| r < first[s + 1]).count();
            updates.push(Update {
                source: k,
                p,
                q,
                local: local.len(),
            });
            local.extend(krows[p..].iter().map(|&r| map[r]));
            if q < krows.len() {
                file(k, q, &mut head, &mut link, &mut next_row);
            }
            k = next;
        }
        updates_ptr.push(updates.len());
        let w = first[s + 1] - first[s];
        if srows.len() > w {
            file(s, w, &mut head, &mut link, &mut next_row);
        }
    }
    (updates_ptr, updates, local)
}

#[cfg(test)]
mod tests;
