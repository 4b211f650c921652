//! The columns of the format (names, which kind of file they belong to, units, common aliases)
//! and the classification of a header cell into a column or the error to raise.

use super::*;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum FileKind {
    Curves,
    Summary,
}

impl FileKind {
    pub(super) fn label(self) -> &'static str {
        match self {
            FileKind::Curves => "curves",
            FileKind::Summary => "summary",
        }
    }
}

/// Which kinds of file a column belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Belongs {
    Both,
    Curves,
    Summary,
}

pub(super) const TEST_ID: &str = "test_id";
pub(super) const CONFINING: &str = "confining_mpa";
pub(super) const AXIAL: &str = "axial_strain";
pub(super) const DEVIATORIC: &str = "deviatoric_stress_mpa";
pub(super) const LATERAL: &str = "lateral_strain";
pub(super) const VOLUMETRIC: &str = "volumetric_strain";
pub(super) const CRACKS: &str = "cracks";
pub(super) const TENSILE_CRACKS: &str = "tensile_cracks";
pub(super) const PEAK: &str = "peak_deviatoric_stress_mpa";
pub(super) const YOUNGS: &str = "youngs_modulus_gpa";
pub(super) const POISSON: &str = "poisson_ratio";
pub(super) const STRAIN_AT_PEAK: &str = "axial_strain_at_peak";

/// Every column of the format.
pub(super) const COLUMNS: &[(&str, Belongs)] = &[
    (TEST_ID, Belongs::Both),
    (CONFINING, Belongs::Both),
    (AXIAL, Belongs::Curves),
    (DEVIATORIC, Belongs::Curves),
    (LATERAL, Belongs::Curves),
    (VOLUMETRIC, Belongs::Curves),
    (CRACKS, Belongs::Curves),
    (TENSILE_CRACKS, Belongs::Curves),
    (PEAK, Belongs::Summary),
    (YOUNGS, Belongs::Summary),
    (POISSON, Belongs::Summary),
    (STRAIN_AT_PEAK, Belongs::Summary),
];

pub(super) const CURVE_REQUIRED: &[&str] = &[CONFINING, AXIAL, DEVIATORIC];
pub(super) const SUMMARY_QUANTITIES: &[&str] = &[PEAK, YOUNGS, POISSON, STRAIN_AT_PEAK];

/// Quantity bases, longest first, with the column name that carries the right unit.
pub(super) const UNIT_BASES: &[(&str, &str)] = &[
    ("peak_deviatoric_stress", PEAK),
    ("axial_strain_at_peak", STRAIN_AT_PEAK),
    ("deviatoric_stress", DEVIATORIC),
    ("volumetric_strain", VOLUMETRIC),
    ("youngs_modulus", YOUNGS),
    ("lateral_strain", LATERAL),
    ("poisson_ratio", POISSON),
    ("axial_strain", AXIAL),
    ("confining", CONFINING),
];

/// Unit suffixes recognised in headers (normalised: lower case, `_` separators, `%` = percent).
pub(super) const UNIT_WORDS: &[&str] = &[
    "pa",
    "kpa",
    "mpa",
    "gpa",
    "hpa",
    "psi",
    "ksi",
    "bar",
    "kbar",
    "mbar",
    "atm",
    "n_mm2",
    "kn_m2",
    "kg_cm2",
    "percent",
    "pct",
    "perc",
    "permil",
    "permille",
    "ppm",
    "microstrain",
    "ustrain",
    "mustrain",
    "me",
    "mm_mm",
    "m_m",
    "frac",
    "fraction",
    "mm",
    "um",
];

/// Common names people use, with the format's name.
pub(super) const ALIASES: &[(&str, &str)] = &[
    ("id", TEST_ID),
    ("test", TEST_ID),
    ("sample", TEST_ID),
    ("sample_id", TEST_ID),
    ("specimen", TEST_ID),
    ("specimen_id", TEST_ID),
    ("sigma3", CONFINING),
    ("sigma_3", CONFINING),
    ("s3", CONFINING),
    ("confinement", CONFINING),
    ("confining_stress", CONFINING),
    ("confining_pressure", CONFINING),
    ("q", DEVIATORIC),
    ("deviator", DEVIATORIC),
    ("deviatoric", DEVIATORIC),
    ("differential_stress", DEVIATORIC),
    ("sigma1_sigma3", DEVIATORIC),
    ("strain", AXIAL),
    ("eps_a", AXIAL),
    ("epsilon_a", AXIAL),
    ("axial", AXIAL),
    ("eps_l", LATERAL),
    ("radial_strain", LATERAL),
    ("eps_v", VOLUMETRIC),
    ("ae", CRACKS),
    ("ae_count", CRACKS),
    ("crack_count", CRACKS),
    ("cracks_tensile", TENSILE_CRACKS),
    ("tensile_crack_count", TENSILE_CRACKS),
    ("peak", PEAK),
    ("peak_strength", PEAK),
    ("ucs", PEAK),
    ("e", YOUNGS),
    ("young", YOUNGS),
    ("youngs_modulus", YOUNGS),
    ("young_s_modulus_gpa", YOUNGS),
    ("e_gpa", YOUNGS),
    ("nu", POISSON),
    ("poisson", POISSON),
    ("poissons_ratio", POISSON),
    ("poisson_s_ratio", POISSON),
    ("peak_strain", STRAIN_AT_PEAK),
];

/// Lower case, every run of non-alphanumerics one `_`, `%` spelt `percent`, µ spelt `u`.
pub(super) fn normalise(name: &str) -> String {
    let mut out = String::new();
    for c in name.trim().chars().flat_map(char::to_lowercase) {
        let piece: &str = match c {
            '%' => "_percent_",
            '‰' => "_permil_",
            'µ' | 'μ' => "u",
            c if c.is_ascii_alphanumeric() => {
                out.push(c);
                continue;
            }
            _ => "_",
        };
        out.push_str(piece);
    }
    let mut collapsed = String::new();
    for part in out.split('_').filter(|p| !p.is_empty()) {
        if !collapsed.is_empty() {
            collapsed.push('_');
        }
        collapsed.push_str(part);
    }
    collapsed
}

pub(super) fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The known column closest to `raw`.
pub(super) fn closest_column(raw: &str) -> &'static str {
    let norm = normalise(raw);
    if let Some((_, name)) = ALIASES.iter().find(|(a, _)| *a == norm) {
        return name;
    }
    COLUMNS
        .iter()
        .map(|(name, _)| *name)
        .chain(ALIASES.iter().map(|(a, _)| *a))
        .map(|cand| (levenshtein(&norm, cand), cand))
        .min_by_key(|(d, _)| *d)
        .map(|(_, cand)| {
            ALIASES
                .iter()
                .find(|(a, _)| *a == cand)
                .map_or(cand, |(_, name)| *name)
        })
        .unwrap_or(TEST_ID)
}

/// Classify one header cell: the canonical name, or the error to raise.
pub(super) fn classify_header(raw: &str) -> Result<&'static str, (MeasuredErrorKind, String)> {
    let lower = raw.trim().to_lowercase();
    if let Some((name, _)) = COLUMNS.iter().find(|(name, _)| *name == lower) {
        return Ok(name);
    }
    let norm = normalise(raw);
    for (base, canonical) in UNIT_BASES {
        let unit = if norm == *base {
            Some("")
        } else {
            norm.strip_prefix(base)
                .and_then(|rest| rest.strip_prefix('_'))
                .filter(|rest| UNIT_WORDS.contains(rest))
        };
        let Some(unit) = unit else { continue };
        if norm == *canonical {
            // Right name, other spelling (e.g. `Confining (MPa)`): not a unit problem.
            break;
        }
        let is_strain = canonical.contains("strain");
        let what = if unit.is_empty() {
            "no unit in the column name".to_string()
        } else {
            format!("the column name says `{unit}`")
        };
        let hint = if is_strain {
            "give strain as a fraction (1.2 % -> 0.012), with no unit in the name".to_string()
        } else if *canonical == POISSON {
            "Poisson's ratio is dimensionless (0.25, not 25 %)".to_string()
        } else if *canonical == YOUNGS {
            "moduli in GPa (MPa / 1000)".to_string()
        } else {
            "stresses in MPa (kPa / 1000, psi x 0.006895)".to_string()
        };
        let kind = MeasuredErrorKind::UnsupportedUnit;
        let use_what = if is_strain {
            format!("`{canonical}` / strain as a fraction")
        } else {
            format!("`{canonical}`")
        };
        return Err((
            kind,
            format!(
                "mixed/unsupported units: use {use_what} ({what}; {hint}). rockdem reads MPa, GPa \
                 and strains as fractions only and does not convert units"
            ),
        ));
    }
    Err((
        MeasuredErrorKind::UnknownColumn,
        format!(
            "unknown column `{}`; did you mean `{}`? Known columns: {}",
            raw.trim(),
            closest_column(raw),
            COLUMNS
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    ))
}
