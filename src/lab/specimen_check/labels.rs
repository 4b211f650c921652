//! How findings name spheres and pairs: file lines (or positions in the set), lists of lines with
//! at most [`MAX_QUOTED`] quoted, the capped lists of the lowest-line pairs, and lengths in metres.

use std::collections::BinaryHeap;

/// Lines quoted in a finding that lists spheres (isolated, too small), and error findings quoted
/// by [`validate_spheres`].
pub(super) const MAX_QUOTED: usize = 10;

/// Where sphere `i` is: its file line, or its 1-based position in the set.
pub(super) struct Labels<'a>(pub(super) Option<&'a [u64]>);

impl Labels<'_> {
    pub(super) fn key(&self, i: usize) -> u64 {
        self.0.map_or(i as u64 + 1, |l| l[i])
    }

    pub(super) fn one(&self, i: usize) -> String {
        match self.0 {
            Some(l) => format!("line {}", l[i]),
            None => format!("sphere {}", i + 1),
        }
    }

    pub(super) fn pair(&self, i: usize, j: usize) -> String {
        let (a, b) = (self.key(i), self.key(j));
        let (a, b) = (a.min(b), a.max(b));
        match self.0 {
            Some(_) => format!("lines {a} and {b}"),
            None => format!("spheres {a} and {b}"),
        }
    }

    /// "lines 3, 7 and 9" of the spheres `idx` (sorted by key), at most `MAX_QUOTED` quoted.
    pub(super) fn list(&self, idx: &[usize]) -> String {
        let mut keys: Vec<u64> = idx.iter().map(|&i| self.key(i)).collect();
        keys.sort_unstable();
        let word = match (self.0.is_some(), keys.len() == 1) {
            (true, true) => "line",
            (true, false) => "lines",
            (false, true) => "sphere",
            (false, false) => "spheres",
        };
        let shown: Vec<String> = keys
            .iter()
            .take(MAX_QUOTED)
            .map(|k| k.to_string())
            .collect();
        let rest = keys.len().saturating_sub(MAX_QUOTED);
        let body = if rest > 0 {
            format!("{} and {rest} more", shown.join(", "))
        } else if shown.len() > 1 {
            let (last, first) = shown.split_last().expect("two or more");
            format!("{} and {last}", first.join(", "))
        } else {
            shown.join("")
        };
        format!("{word} {body}")
    }
}

/// The `cap` smallest items pushed, and how many were pushed.
pub(super) struct Lowest<T: Ord> {
    heap: BinaryHeap<T>,
    cap: usize,
    total: usize,
}

impl<T: Ord> Lowest<T> {
    pub(super) fn new(cap: usize) -> Self {
        Self {
            heap: BinaryHeap::new(),
            cap,
            total: 0,
        }
    }

    pub(super) fn push(&mut self, x: T) {
        self.total += 1;
        if self.heap.len() < self.cap {
            self.heap.push(x);
        } else if self.heap.peek().is_some_and(|top| x < *top) {
            self.heap.pop();
            self.heap.push(x);
        }
    }

    pub(super) fn into_sorted(self) -> (Vec<T>, usize) {
        let total = self.total;
        (self.heap.into_sorted_vec(), total)
    }
}

/// Format a length in metres with 3 significant digits.
pub(super) fn len_m(x: f64) -> String {
    format!("{x:.3e} m")
}
