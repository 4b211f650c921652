//! Value parsers for command-line options, so that every option is checked by `clap` before any
//! work starts: the error names the option, the value and the allowed range.
//!
//! Ranges: worker counts (`--jobs`, `--threads`) are 0 (all cores) up to the cores of this
//! machine, since runs are CPU-bound and more workers than cores only slow every run down;
//! physical values use the same ranges as the config fields they override (`specimen.scale`,
//! `test.axial_strain_rate_per_s`, `test.confining_mpa`).

pub use crate::exec::cores;

fn number(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{s} is not a finite number"))
    }
}

fn integer(s: &str) -> Result<usize, String> {
    s.trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a whole number ≥ 0"))
}

fn in_range(v: f64, lo: f64, lo_inc: bool, hi: f64, hi_inc: bool) -> Result<f64, String> {
    let ok = (if lo_inc { v >= lo } else { v > lo }) && (if hi_inc { v <= hi } else { v < hi });
    if ok {
        Ok(v)
    } else {
        Err(format!(
            "{v} is out of range (allowed: {}{lo}, {hi}{})",
            if lo_inc { "[" } else { "(" },
            if hi_inc { "]" } else { ")" }
        ))
    }
}

fn int_in(s: &str, lo: usize, hi: usize) -> Result<usize, String> {
    let v = integer(s)?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is out of range (allowed: {lo} to {hi})"))
    }
}

/// `--jobs`, `--threads`: 0 (all cores) to the cores of this machine.
pub fn workers(s: &str) -> Result<usize, String> {
    let n = cores();
    let v = integer(s)?;
    if v <= n {
        Ok(v)
    } else {
        Err(format!(
            "{v} is more than the {n} core(s) of this machine (allowed: 0 = all cores, or 1 to \
             {n}); runs are CPU-bound, so more workers than cores only slow each one down"
        ))
    }
}

/// `--scale`: the specimen scale, (0, 4] as `specimen.scale`.
pub fn scale(s: &str) -> Result<f64, String> {
    in_range(number(s)?, 0.0, false, 4.0, true)
}

/// `--rate`: axial strain rate [1/s], (0, 100] as `test.axial_strain_rate_per_s`.
pub fn rate(s: &str) -> Result<f64, String> {
    in_range(number(s)?, 0.0, false, 100.0, true)
}

/// A confining stress [MPa]: [0, 500] (0 = unconfined), as `test.confining_mpa` plus UCS.
pub fn sigma3(s: &str) -> Result<f64, String> {
    in_range(
        number(s)?,
        0.0,
        true,
        crate::lab::measured::MAX_CONFINING_MPA,
        true,
    )
}

/// A relative noise level: [0, 0.5] of each test's peak.
pub fn noise(s: &str) -> Result<f64, String> {
    in_range(number(s)?, 0.0, true, 0.5, true)
}

/// Points per synthetic curve: 3 (the least a curve may have) to 100,000.
pub fn curve_points(s: &str) -> Result<usize, String> {
    int_in(s, 3, 100_000)
}

/// Model evaluations of a calibration: 1 to 100,000 (checked against the parameter count later).
pub fn budget(s: &str) -> Result<usize, String> {
    int_in(s, 1, 100_000)
}

/// 0 for `none`, or a count that `count` accepts; its error then adds that 0 is allowed too.
fn zero_or(
    s: &str,
    none: &str,
    count: impl Fn(&str) -> Result<usize, String>,
) -> Result<usize, String> {
    if integer(s)? == 0 {
        Ok(0)
    } else {
        count(s).map_err(|e| format!("{e}; or 0 for {none}"))
    }
}

/// Model evaluations of a calibration that may be left out: 0 (none) or [`budget`].
pub fn budget_or_none(s: &str) -> Result<usize, String> {
    zero_or(s, "none", budget)
}

/// Evaluations of a calibration sequence: 0 (none), or from the start plus one step
/// ([`crate::fit::sequence::min_evaluations`]) to 100,000.
pub fn sequence_budget(s: &str) -> Result<usize, String> {
    let least = crate::fit::sequence::min_evaluations();
    zero_or(s, "no sequence", |s| int_in(s, least, 100_000))
}

/// Points per sweep: 2 to 100.
pub fn sweep_points(s: &str) -> Result<usize, String> {
    int_in(s, 2, 100)
}

/// A count of at least 1 (steps, repeats).
pub fn at_least_one(s: &str) -> Result<u64, String> {
    let v = integer(s)?;
    if v >= 1 {
        Ok(v as u64)
    } else {
        Err("0 is out of range (allowed: 1 or more)".into())
    }
}

/// A count of at least 1, as `usize`.
pub fn at_least_one_usize(s: &str) -> Result<usize, String> {
    at_least_one(s).map(|v| v as usize)
}

/// Mean coordination number: (0, 12].
pub fn coordination(s: &str) -> Result<f64, String> {
    in_range(number(s)?, 0.0, false, 12.0, true)
}

/// Verlet skin fraction: (0, 2] as `engine.verlet_skin_fraction`.
pub fn skin_fraction(s: &str) -> Result<f64, String> {
    in_range(number(s)?, 0.0, false, 2.0, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parsers_refuse_out_of_range_and_non_numbers_with_the_range() {
        assert!(workers("0").is_ok());
        assert!(workers(&cores().to_string()).is_ok());
        let e = workers(&(cores() + 1).to_string()).unwrap_err();
        assert!(e.contains("core") && e.contains("allowed"), "{e}");
        assert!(workers("-1").unwrap_err().contains("not a whole number"));
        assert!(noise("-1").unwrap_err().contains("[0, 0.5]"));
        assert!(noise("NaN").unwrap_err().contains("not a finite number"));
        assert!(sweep_points("1").unwrap_err().contains("2 to 100"));
        assert!(curve_points("0").unwrap_err().contains("3 to 100000"));
        assert!(budget("0").unwrap_err().contains("1 to 100000"));
        assert_eq!(budget_or_none("0"), Ok(0));
        assert!(
            budget_or_none("100001")
                .unwrap_err()
                .ends_with("; or 0 for none")
        );
        assert!(
            budget_or_none("100001")
                .unwrap_err()
                .contains("1 to 100000")
        );
        assert!(
            budget_or_none("x")
                .unwrap_err()
                .contains("not a whole number")
        );
        assert!(scale("0").unwrap_err().contains("(0, 4]"));
        assert!(sigma3("1e6").unwrap_err().contains("500"));
        assert_eq!(rate("2.5"), Ok(2.5));
    }
}
