//! A sparse matrix stored by lines (rows or columns), for the simplex's rows and columns and the
//! factorisations of large chains.

/// A sparse matrix stored by lines (rows or columns): `(index, value)` pairs, line after line.
#[derive(Debug, Clone, PartialEq)]
pub struct Sparse {
    /// Where each line starts in `entries`, and where the last ends.
    starts: Vec<usize>,
    entries: Vec<(usize, f64)>,
}

impl Sparse {
    pub fn with_capacity(lines: usize, entries: usize) -> Self {
        let mut starts = Vec::with_capacity(lines + 1);
        starts.push(0);
        Self {
            starts,
            entries: Vec::with_capacity(entries),
        }
    }

    /// Adds an entry to the current line.
    pub fn push(&mut self, index: usize, value: f64) {
        self.entries.push((index, value));
    }

    /// Closes the current line.
    pub fn end_line(&mut self) {
        self.starts.push(self.entries.len());
    }

    /// The entries of line `k`.
    pub fn line(&self, k: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.entries(k).iter().copied()
    }

    /// The entries of line `k`, as a slice.
    pub fn entries(&self, k: usize) -> &[(usize, f64)] {
        &self.entries[self.starts[k]..self.starts[k + 1]]
    }

    /// Number of closed lines.
    pub fn lines(&self) -> usize {
        self.starts.len() - 1
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.entries.len()
    }

    /// A 64-bit fingerprint of the matrix (its shape, every index and every value's bits), to
    /// tell whether a kept basis inverse belongs to it. A collision could only hand a solve a
    /// wrong inverse, whose answer then fails its proof against the data.
    pub fn fingerprint(&self, other_lines: usize) -> u64 {
        const K: u64 = 0x9E37_79B9_7F4A_7C15;
        let mix = |h: u64, v: u64| (h ^ v).wrapping_mul(K).rotate_left(29);
        let mut h = mix(mix(0, self.starts.len() as u64), other_lines as u64);
        for &s in &self.starts {
            h = mix(h, s as u64);
        }
        for &(j, v) in &self.entries {
            h = mix(mix(h, j as u64), v.to_bits());
        }
        h
    }

    /// The same matrix by the other lines, of which there are `lines`.
    pub fn transpose(&self, lines: usize) -> Self {
        let mut counts = vec![0usize; lines + 1];
        for (j, _) in &self.entries {
            counts[j + 1] += 1;
        }
        for j in 0..lines {
            counts[j + 1] += counts[j];
        }
        let mut next = counts.clone();
        let mut entries = vec![(0, 0.0); self.entries.len()];
        for k in 0..self.starts.len() - 1 {
            for (j, c) in self.line(k) {
                entries[next[j]] = (k, c);
                next[j] += 1;
            }
        }
        Self {
            starts: counts,
            entries,
        }
    }
}
