//! Cell-grid neighbour search. Pairs (i < j) with |xj − xi| < Ri + Rj + extra are found by binning
//! centres in cubic cells of edge h ≥ 2·R_max + extra (so every such pair lies in adjacent cells),
//! counting-sorting particles by cell and scanning the 27 neighbouring cells. The output is sorted by
//! (i, j) and independent of the thread count (fixed-size chunks, concatenated in order).

use super::V3;
use rayon::prelude::*;

const CHUNK: usize = 1024;

/// Reusable scratch for the grid.
#[derive(Debug, Clone, Default)]
pub struct NeighborGrid {
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    cell_of: Vec<u32>,
}

impl NeighborGrid {
    /// All pairs closer than Ri + Rj + `extra` [m], sorted by (i, j), written to `out`.
    pub fn find_pairs(
        &mut self,
        pos: &[V3],
        radius: &[f64],
        extra: f64,
        out: &mut Vec<(u32, u32)>,
    ) {
        out.clear();
        let n = pos.len();
        if n < 2 {
            return;
        }
        let r_max = radius.iter().cloned().fold(0.0, f64::max);
        let mut lo = pos[0];
        let mut hi = pos[0];
        for p in pos {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let mut h = 2.0 * r_max + extra;
        let extent = hi - lo;
        // Cap the number of cells at ~8 per particle (sparse or very elongated sets).
        loop {
            let cells: f64 = (0..3).map(|a| (extent[a] / h).floor() + 1.0).product();
            if cells <= 8.0 * n as f64 + 64.0 {
                break;
            }
            h *= 1.5;
        }
        let dims = [0, 1, 2].map(|a| ((extent[a] / h).floor() as usize) + 1);
        let ncell = dims[0] * dims[1] * dims[2];
        let cell_index = |p: &V3| -> [usize; 3] {
            [0, 1, 2].map(|a| (((p[a] - lo[a]) / h) as usize).min(dims[a] - 1))
        };
        self.cell_of.clear();
        self.cell_of.extend(pos.iter().map(|p| {
            let c = cell_index(p);
            (c[0] + dims[0] * (c[1] + dims[1] * c[2])) as u32
        }));
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        let mut fill = self.cell_start.clone();
        self.cell_items.clear();
        self.cell_items.resize(n, 0);
        for (p, &c) in self.cell_of.iter().enumerate() {
            self.cell_items[fill[c as usize] as usize] = p as u32;
            fill[c as usize] += 1;
        }
        let (cell_start, cell_items) = (&self.cell_start, &self.cell_items);
        let nchunks = n.div_ceil(CHUNK);
        let parts: Vec<Vec<(u32, u32)>> = (0..nchunks)
            .into_par_iter()
            .map(|c| {
                let mut local = Vec::new();
                let mut row: Vec<u32> = Vec::new();
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    row.clear();
                    let ci = cell_index(&pos[i]);
                    let (xi, ri) = (pos[i], radius[i]);
                    for dz in -1i64..=1 {
                        let z = ci[2] as i64 + dz;
                        if z < 0 || z >= dims[2] as i64 {
                            continue;
                        }
                        for dy in -1i64..=1 {
                            let y = ci[1] as i64 + dy;
                            if y < 0 || y >= dims[1] as i64 {
                                continue;
                            }
                            for dx in -1i64..=1 {
                                let x = ci[0] as i64 + dx;
                                if x < 0 || x >= dims[0] as i64 {
                                    continue;
                                }
                                let cell =
                                    x as usize + dims[0] * (y as usize + dims[1] * z as usize);
                                for &j in &cell_items
                                    [cell_start[cell] as usize..cell_start[cell + 1] as usize]
                                {
                                    if (j as usize) <= i {
                                        continue;
                                    }
                                    let cut = ri + radius[j as usize] + extra;
                                    if (pos[j as usize] - xi).norm_squared() < cut * cut {
                                        row.push(j);
                                    }
                                }
                            }
                        }
                    }
                    row.sort_unstable();
                    local.extend(row.iter().map(|&j| (i as u32, j)));
                }
                local
            })
            .collect();
        for part in parts {
            out.extend_from_slice(&part);
        }
    }
}
