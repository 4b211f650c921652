//! Close pairs of a packing by a cell list (see "Neighbour search" in [`super`]): cells of edge
//! h = 2·R_cap + g [m], R_cap = min(R_max, [`CELL_RADIUS_OVER_MEDIAN`]·R_median), each pair visited
//! once by its larger sphere, which scans the cells within its reach 2R + g.

use crate::engine::V3;
use std::collections::HashMap;

/// Largest radius over the median radius for which the cell edge follows the largest radius.
const CELL_RADIUS_OVER_MEDIAN: f64 = 4.0;

/// Calls `visit(i, j, d)` once for every pair i ≠ j of the spheres `idx` with centre distance
/// d ≤ Rᵢ + Rⱼ + `gap` (i is the larger sphere of the pair, the lower index on equal radii).
/// All of `idx` must have finite centres and positive finite radii.
pub(super) fn for_each_close_pair(
    pos: &[V3],
    rad: &[f64],
    idx: &[usize],
    gap: f64,
    mut visit: impl FnMut(usize, usize, f64),
) {
    if idx.len() < 2 {
        return;
    }
    let r_max = idx.iter().map(|&i| rad[i]).fold(0.0, f64::max);
    let mut sorted: Vec<f64> = idx.iter().map(|&i| rad[i]).collect();
    let mid = sorted.len() / 2;
    let (_, &mut median, _) = sorted.select_nth_unstable_by(mid, f64::total_cmp);
    let r_cap = r_max.min(CELL_RADIUS_OVER_MEDIAN * median);
    let h = 2.0 * r_cap + gap;
    let lo = idx
        .iter()
        .fold(V3::repeat(f64::INFINITY), |a, &i| a.inf(&pos[i]));
    let cell_of = |p: &V3| -> (i64, i64, i64) {
        let c = (p - lo) / h;
        (
            c[0].floor() as i64,
            c[1].floor() as i64,
            c[2].floor() as i64,
        )
    };
    let mut cells: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
    for &i in idx {
        cells.entry(cell_of(&pos[i])).or_default().push(i);
    }
    let mut test = |i: usize, j: usize| {
        let owned = rad[j] < rad[i] || (rad[j] == rad[i] && j > i);
        if owned {
            let d = (pos[j] - pos[i]).norm();
            if d <= rad[i] + rad[j] + gap {
                visit(i, j, d);
            }
        }
    };
    for &i in idx {
        let reach = 2.0 * rad[i] + gap;
        let k = ((reach / h).ceil() as i64).max(1);
        let c = cell_of(&pos[i]);
        let span = 2 * k as u128 + 1;
        if span * span * span > cells.len() as u128 {
            // A sphere much larger than the cells: scan the occupied cells instead of its box.
            for (cc, members) in &cells {
                let near =
                    (cc.0 - c.0).abs() <= k && (cc.1 - c.1).abs() <= k && (cc.2 - c.2).abs() <= k;
                if near {
                    for &j in members {
                        test(i, j);
                    }
                }
            }
        } else {
            for dz in -k..=k {
                for dy in -k..=k {
                    for dx in -k..=k {
                        let key = (
                            c.0.saturating_add(dx),
                            c.1.saturating_add(dy),
                            c.2.saturating_add(dz),
                        );
                        if let Some(members) = cells.get(&key) {
                            for &j in members {
                                test(i, j);
                            }
                        }
                    }
                }
            }
        }
    }
}
