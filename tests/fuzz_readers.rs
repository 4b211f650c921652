//! The input readers never panic: arbitrary bytes (including invalid UTF-8) and mutated copies of
//! the repository's own input files, fed to the study-config, sweep, measurement and sphere
//! readers, give either `Ok` or an error with a non-empty message. Measurement errors name the
//! file they are about. Configs that parse are also validated (which must not panic either).

use std::path::{Path, PathBuf};
use std::sync::LazyLock;

use proptest::prelude::*;
use proptest::sample::Index;
use rockdem::lab::effects::Effect;
use rockdem::lab::measured::{MANIFEST_NAME, MeasuredError, Measurements};
use rockdem::lab::specimen::Spheres;
use rockdem::lab::study::RunConfig;

/// Cases per property; the whole file runs in a few seconds with this.
const CASES: u32 = 256;

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn read_repo(rel: &str) -> Vec<u8> {
    std::fs::read(repo(rel)).unwrap_or_else(|e| panic!("cannot read {rel}: {e}"))
}

/// The first `n` lines of a repository file (with their newlines).
fn head_lines(rel: &str, n: usize) -> Vec<u8> {
    let bytes = read_repo(rel);
    let mut out = Vec::new();
    for line in bytes.split_inclusive(|&b| b == b'\n').take(n) {
        out.extend_from_slice(line);
    }
    out
}

/// Lines starting with `# ` that look like data rows, uncommented (the templates' example rows).
fn uncomment_rows(bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(bytes.len());
    for line in bytes.split_inclusive(|&b| b == b'\n') {
        match line.strip_prefix(b"# ") {
            Some(rest) if rest.contains(&b',') && !rest.contains(&b' ') => {
                out.extend_from_slice(rest);
            }
            _ => out.extend_from_slice(line),
        }
    }
    out
}

// ---------------------------------------------------------------------------------------- seeds

/// Valid study configs: the shipped ones, and the default with every effect switched on, written
/// out in full (every key of the format appears once).
static CONFIG_SEEDS: LazyLock<Vec<Vec<u8>>> = LazyLock::new(|| {
    let mut seeds: Vec<Vec<u8>> = [
        "configs/gpm-text-implied.toml",
        "configs/gpm-fast.toml",
        "configs/gpm-quasistatic.toml",
        "configs/hpm-text-implied.toml",
    ]
    .iter()
    .map(|p| read_repo(p))
    .collect();
    let full = RunConfig {
        effects: Effect::catalogue()
            .into_iter()
            // One contact-stiffness model per config: Hertz–Mindlin stands for them.
            .filter(|e| !["crack_closure", "stress_stiffening"].contains(&e.kind().as_str()))
            .collect(),
        specimen_path: Some(PathBuf::from("specimen/spheres.csv")),
        ..RunConfig::embedded_default()
    };
    seeds.push(
        toml::to_string(&full)
            .expect("a config serialises")
            .into_bytes(),
    );
    let mut with_effects = read_repo("configs/gpm-text-implied.toml");
    with_effects.extend_from_slice(
        br#"
[[effects]]
kind = "strength_scatter"
distribution = "weibull"
weibull_modulus = 4.0

[[effects]]
kind = "hertz_stiffness"
shear_modulus_gpa = 15.0

[[effects]]
kind = "layer_anisotropy"
layer_thickness_mm = 2.0
layer_normal = [0.0, 0.0, 1.0]
strength_factor = 0.5
"#,
    );
    seeds.push(with_effects);
    seeds
});

/// Sweep configs: a study config plus a `[sweep]` table (the second one with a value out of
/// range, so that its expansion fails).
static SWEEP_SEEDS: LazyLock<Vec<Vec<u8>>> = LazyLock::new(|| {
    let sweep = br#"
[sweep]
parameter = "material.bond_cohesion_mpa"
values = [10.0, 30.0]
also = ["material.bond_tensile_strength_mpa"]
"#;
    let mut a = read_repo("configs/gpm-text-implied.toml");
    a.extend_from_slice(sweep);
    let b = br#"name = "coh"
[specimen]
scale = 0.3
[test]
confining_mpa = [3.0]
[sweep]
parameter = "test.max_axial_strain"
values = [0.01, 0.02, 0.6]
"#
    .to_vec();
    vec![a, b]
});

/// A valid curves file with two tests and every optional column.
const CURVES: &str = "\
test_id,confining_mpa,axial_strain,deviatoric_stress_mpa,lateral_strain,volumetric_strain,cracks
T3,3,0.0000,0.00,0.00000,0.00000,0
T3,3,0.0025,7.33,-0.00059,0.00132,0
T3,3,0.0050,14.65,-0.00117,0.00266,2
T3,3,0.0075,20.10,,,5
T6,6,0.0000,0.00,0.00000,0.00000,0
T6,6,0.0030,11.00,-0.00060,0.00180,1
T6,6,0.0060,22.00,-0.00130,0.00340,3
T6,6,0.0090,30.50,-0.00200,0.00500,9
";

/// A summary of the two tests of [`CURVES`] that agrees with them.
const MATCHED_SUMMARY: &str = "\
test_id,confining_mpa,peak_deviatoric_stress_mpa,youngs_modulus_gpa,poisson_ratio,\
    axial_strain_at_peak
T3,3,20.10,2.93,0.23,0.0075
T6,6,30.50,3.67,0.22,0.0090
";

/// [`CURVES`] and [`MATCHED_SUMMARY`], the two halves of one data set.
static MATCHED_SET: LazyLock<[Vec<Vec<u8>>; 2]> = LazyLock::new(|| {
    [
        vec![CURVES.as_bytes().to_vec()],
        vec![MATCHED_SUMMARY.as_bytes().to_vec()],
    ]
});

/// Valid measurement CSVs (both kinds, with and without comments).
static MEASURED_SEEDS: LazyLock<Vec<Vec<u8>>> = LazyLock::new(|| {
    let curves_template = read_repo("measurements/template-curves.csv");
    let summary_template = read_repo("measurements/template-summary.csv");
    vec![
        read_repo("measurements/paper-3dp-experiment/summary.csv"),
        uncomment_rows(&curves_template),
        uncomment_rows(&summary_template),
        curves_template,
        summary_template,
        CURVES.as_bytes().to_vec(),
        b"confining_mpa,axial_strain,deviatoric_stress_mpa\n0,0,0\n0,0.001,5\n0,0.002,9\n".to_vec(),
    ]
});

/// Valid manifests (the CSVs they name are written next to them).
static MANIFEST_SEEDS: LazyLock<Vec<Vec<u8>>> = LazyLock::new(|| {
    vec![
        read_repo("measurements/paper-3dp-experiment/measured.toml"),
        b"name = \"both\"\ncurves = [\"curves.csv\"]\nsummary = \"summary.csv\"\nnotes = \"n\"\n"
            .to_vec(),
        b"curves = [\"curves.csv\", \"other.csv\"]\n".to_vec(),
    ]
});

/// A valid sphere file: the first 200 lines of the benchmark specimen.
static SPHERE_SEEDS: LazyLock<Vec<Vec<u8>>> = LazyLock::new(|| {
    vec![
        head_lines("benches/data/gpm-9551.csv", 200),
        b"# comment\nradius , z, y, x,extra\n1e-3,0,0,0,a\n".to_vec(),
    ]
});

// ------------------------------------------------------------------------------------ mutations

/// Values put in place of a number, a CSV cell or a TOML value: special and extreme numbers,
/// number spellings the formats do not allow, empty cells, quotes, other value types.
const VALUE_TOKENS: &[&str] = &[
    "nan",
    "NaN",
    "-nan",
    "inf",
    "-inf",
    "+inf",
    "Infinity",
    "1e400",
    "-1e400",
    "1e-400",
    "-0",
    "-0.0",
    "0",
    "0.0",
    "-1",
    "1",
    "0.5",
    "0.6",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "5e-324",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "99999999999999999999999999999999999999",
    "0x10",
    "0o7",
    "0b1",
    "1_000",
    "+1",
    ".5",
    "5.",
    "1e",
    "1,5",
    "1.5.2",
    "",
    " ",
    "\"\"",
    "\"",
    "\"a,b\"",
    "\"a\nb\"",
    "\"nan\"",
    "'x'",
    "[]",
    "[1, 2, 3]",
    "[nan, inf]",
    "[\"a\", 1]",
    "{}",
    "{ a = 1 }",
    "true",
    "1979-05-27T07:32:00Z",
    "\"\\u0000\"",
    "é",
    "µ",
    "\u{0}",
    "\u{feff}",
];

/// Numbers TOML accepts, at the edges of the configs' ranges and beyond.
const TOML_NUMBERS: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "5e-324",
    "1e-300",
    "-0.0",
    "-0",
    "0",
    "0.0",
    "1",
    "-1",
    "0.5",
    "0.26",
    "0.7",
    "0.70000001",
    "2.0",
    "12",
    "13",
    "100",
    "1024",
    "1025",
    "1e6",
    "1e9",
    "4294967296",
    "9223372036854775807",
    "-9223372036854775808",
];

/// Numbers the CSV readers accept (finite), at the edges of the plausible ranges and beyond.
const CSV_NUMBERS: &[&str] = &[
    "0",
    "-0",
    "0.0",
    "-0.0",
    "1",
    "-1",
    "3",
    "6",
    "3.000000001",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "5e-324",
    "-5e-324",
    "2.2250738585072014e-308",
    "1e-300",
    "1e-10",
    "1e-9",
    "0.001",
    "0.0009",
    "0.1",
    "0.2",
    "0.5",
    "0.50000001",
    "100",
    "500",
    "500.0000001",
    "1000",
    "2000",
    "1e15",
    "123456789012345678901234567890",
];

/// Syntax and names spliced in anywhere: separators, line ends, comment and table markers, column
/// and key names.
const SYNTAX_TOKENS: &[&str] = &[
    "'''",
    "\"\"\"",
    ",",
    ",,",
    ";",
    "\t",
    "\r",
    "\r\n",
    "\n",
    "#",
    "# ",
    "=",
    "= =",
    "[",
    "]",
    "[[",
    "{",
    "}",
    "\\",
    "%",
    "\u{2028}",
    "\u{10ffff}",
    "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[",
    "[[effects]]",
    "[[effects]]\nkind = \"strength_scatter\"\n",
    "[[effects]]\nkind = \"rolling_resistance\"\ncoefficient = nan\n",
    "[[effects]]\nkind = \"layer_anisotropy\"\nlayer_normal = [0.0, 0.0, 0.0]\n",
    "\n[sweep]\n",
    "\n[specimen]\n",
    "\n[specimen.psd]\n",
    "\nkind = \"uniform\"\n",
    "\nkind = \"hpm\"\n",
    "\nvalues = []\n",
    "\nvalues = [1e308, -1e308, nan]\n",
    "\nparameter = \"\"\n",
    "\nparameter = \"a..b\"\n",
    "\nparameter = \"name.x\"\n",
    "\nspecimen_path = \"\"\n",
    "\nthreads = 18446744073709551615\n",
    "test_id",
    "confining_mpa",
    "axial_strain",
    "deviatoric_stress_mpa",
    "lateral_strain",
    "axial_strain_percent",
    "confining_kpa",
    "Confining (MPa)",
    "peak_deviatoric_stress_mpa",
    "youngs_modulus_gpa",
    "x",
    "radius",
    "\ncurves = [\"curves.csv\"]\n",
    "\nsummary = \"summary.csv\"\n",
    "\nsummary = \".\"\n",
    "\nsummary = \"..\"\n",
    "\ncurves = [\"measured.toml\"]\n",
];

/// One edit of an input.
#[derive(Debug, Clone)]
enum Mutation {
    /// Delete `len` bytes at a position.
    Delete(Index, usize),
    /// Insert arbitrary bytes at a position.
    Insert(Index, Vec<u8>),
    /// Overwrite one byte.
    Replace(Index, u8),
    /// Insert a token at a position.
    InsertToken(Index, &'static str),
    /// Replace the n-th number in the file by a token.
    ReplaceNumber(Index, &'static str),
    /// Replace one comma-separated cell of one line by a token.
    ReplaceCell(Index, Index, &'static str),
    /// Replace the value after `=` on one line by a token.
    ReplaceValue(Index, &'static str),
    /// Duplicate a line.
    DuplicateLine(Index),
    /// Delete a line.
    DeleteLine(Index),
    /// Swap two lines.
    SwapLines(Index, Index),
    /// Swap two comma-separated columns on every line.
    SwapColumns(Index, Index),
    /// Cut the input at a position.
    Truncate(Index),
    /// Prepend a UTF-8 byte-order mark.
    Bom,
    /// Every `\n` becomes `\r\n`.
    Crlf,
    /// Every `,` becomes `;`.
    Semicolons,
    /// Remove `# ` at the start of every line that looks like a CSV row.
    Uncomment,
    /// Repeat the whole input.
    Repeat,
}

/// A random edit; `csv` weights the edits towards comma-separated cells rather than TOML values.
fn mutation(csv: bool) -> impl Strategy<Value = Mutation> {
    let (cells, values, swaps) = if csv { (4, 1, 2) } else { (1, 4, 1) };
    let value = || proptest::sample::select(VALUE_TOKENS);
    let token = || {
        prop_oneof![
            proptest::sample::select(VALUE_TOKENS),
            proptest::sample::select(SYNTAX_TOKENS),
        ]
    };
    prop_oneof![
        1 => (any::<Index>(), 1usize..16).prop_map(|(i, n)| Mutation::Delete(i, n)),
        1 => (any::<Index>(), proptest::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(i, b)| Mutation::Insert(i, b)),
        1 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Mutation::Replace(i, b)),
        3 => (any::<Index>(), token()).prop_map(|(i, t)| Mutation::InsertToken(i, t)),
        8 => (any::<Index>(), value()).prop_map(|(i, t)| Mutation::ReplaceNumber(i, t)),
        cells => (any::<Index>(), any::<Index>(), value())
            .prop_map(|(l, c, t)| Mutation::ReplaceCell(l, c, t)),
        values => (any::<Index>(), value()).prop_map(|(l, t)| Mutation::ReplaceValue(l, t)),
        2 => any::<Index>().prop_map(Mutation::DuplicateLine),
        2 => any::<Index>().prop_map(Mutation::DeleteLine),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        swaps => (any::<Index>(), any::<Index>())
            .prop_map(|(a, b)| Mutation::SwapColumns(a, b)),
        1 => any::<Index>().prop_map(Mutation::Truncate),
        1 => Just(Mutation::Bom),
        1 => Just(Mutation::Crlf),
        1 => Just(Mutation::Semicolons),
        2 => Just(Mutation::Uncomment),
        1 => Just(Mutation::Repeat),
    ]
}

/// Lines with their terminators (so joining them gives the input back).
fn lines(bytes: &[u8]) -> Vec<Vec<u8>> {
    bytes
        .split_inclusive(|&b| b == b'\n')
        .map(<[u8]>::to_vec)
        .collect()
}

/// A line without its terminator, and the terminator.
fn split_eol(line: &[u8]) -> (&[u8], &[u8]) {
    let n = line
        .iter()
        .rev()
        .take_while(|&&b| b == b'\n' || b == b'\r')
        .count();
    line.split_at(line.len() - n)
}

/// Byte ranges of the numbers (digit runs with sign, point and exponent) in `bytes`.
fn number_spans(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() {
            let mut start = i;
            if start > 0 && matches!(bytes[start - 1], b'-' | b'+' | b'.') {
                start -= 1;
            }
            let mut end = i;
            while end < bytes.len()
                && (bytes[end].is_ascii_digit()
                    || matches!(bytes[end], b'.' | b'e' | b'E')
                    || (matches!(bytes[end], b'-' | b'+') && matches!(bytes[end - 1], b'e' | b'E')))
            {
                end += 1;
            }
            spans.push((start, end));
            i = end;
        } else {
            i += 1;
        }
    }
    spans
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let pos = |i: &Index, len: usize| i.index(len + 1);
    match m {
        Mutation::Delete(i, n) => {
            let at = pos(i, bytes.len());
            let end = (at + n).min(bytes.len());
            bytes.drain(at..end);
        }
        Mutation::Insert(i, b) => {
            let at = pos(i, bytes.len());
            bytes.splice(at..at, b.iter().copied());
        }
        Mutation::Replace(i, b) => {
            if !bytes.is_empty() {
                let at = i.index(bytes.len());
                bytes[at] = *b;
            }
        }
        Mutation::InsertToken(i, t) => {
            let at = pos(i, bytes.len());
            bytes.splice(at..at, t.bytes());
        }
        Mutation::ReplaceNumber(i, t) => {
            let spans = number_spans(bytes);
            if !spans.is_empty() {
                let (a, b) = spans[i.index(spans.len())];
                bytes.splice(a..b, t.bytes());
            }
        }
        Mutation::ReplaceCell(l, c, t) => {
            let mut ls = lines(bytes);
            let with_comma: Vec<usize> = (0..ls.len()).filter(|&k| ls[k].contains(&b',')).collect();
            if with_comma.is_empty() {
                return;
            }
            let k = with_comma[l.index(with_comma.len())];
            let (body, eol) = split_eol(&ls[k]);
            let mut cells: Vec<Vec<u8>> = body.split(|&b| b == b',').map(<[u8]>::to_vec).collect();
            let n = c.index(cells.len());
            cells[n] = t.as_bytes().to_vec();
            let mut line = cells.join(&b","[..]);
            line.extend_from_slice(eol);
            ls[k] = line;
            *bytes = ls.concat();
        }
        Mutation::ReplaceValue(l, t) => {
            let mut ls = lines(bytes);
            let with_eq: Vec<usize> = (0..ls.len()).filter(|&k| ls[k].contains(&b'=')).collect();
            if with_eq.is_empty() {
                return;
            }
            let k = with_eq[l.index(with_eq.len())];
            let (body, eol) = split_eol(&ls[k]);
            let eq = body.iter().position(|&b| b == b'=').expect("line has `=`");
            let mut line = body[..=eq].to_vec();
            line.push(b' ');
            line.extend_from_slice(t.as_bytes());
            line.extend_from_slice(eol);
            ls[k] = line;
            *bytes = ls.concat();
        }
        Mutation::DuplicateLine(l) => {
            let mut ls = lines(bytes);
            if ls.is_empty() {
                return;
            }
            let k = l.index(ls.len());
            let mut dup = ls[k].clone();
            if !dup.ends_with(b"\n") {
                dup.push(b'\n');
            }
            ls.insert(k, dup);
            *bytes = ls.concat();
        }
        Mutation::DeleteLine(l) => {
            let mut ls = lines(bytes);
            if ls.is_empty() {
                return;
            }
            ls.remove(l.index(ls.len()));
            *bytes = ls.concat();
        }
        Mutation::SwapLines(a, b) => {
            let mut ls = lines(bytes);
            if ls.is_empty() {
                return;
            }
            let (a, b) = (a.index(ls.len()), b.index(ls.len()));
            ls.swap(a, b);
            if ls.iter().rev().skip(1).any(|l| !l.ends_with(b"\n")) {
                // The unterminated last line moved up: terminate it.
                for l in ls.iter_mut().rev().skip(1) {
                    if !l.ends_with(b"\n") {
                        l.push(b'\n');
                    }
                }
            }
            *bytes = ls.concat();
        }
        Mutation::SwapColumns(a, b) => {
            let mut ls = lines(bytes);
            for line in &mut ls {
                let (body, eol) = split_eol(line);
                let mut cells: Vec<&[u8]> = body.split(|&b| b == b',').collect();
                let (i, j) = (a.index(cells.len()), b.index(cells.len()));
                cells.swap(i, j);
                let mut out = cells.join(&b","[..]);
                out.extend_from_slice(eol);
                *line = out;
            }
            *bytes = ls.concat();
        }
        Mutation::Truncate(i) => {
            let at = pos(i, bytes.len());
            bytes.truncate(at);
        }
        Mutation::Bom => {
            bytes.splice(0..0, "\u{feff}".bytes());
        }
        Mutation::Crlf => {
            let mut out = Vec::with_capacity(bytes.len() + bytes.len() / 16);
            for &b in bytes.iter() {
                if b == b'\n' {
                    out.push(b'\r');
                }
                out.push(b);
            }
            *bytes = out;
        }
        Mutation::Semicolons => {
            for b in bytes.iter_mut() {
                if *b == b',' {
                    *b = b';';
                }
            }
        }
        Mutation::Uncomment => *bytes = uncomment_rows(bytes),
        Mutation::Repeat => {
            if bytes.len() < 20_000 {
                let copy = bytes.clone();
                bytes.extend_from_slice(&copy);
            }
        }
    }
}

/// One of `seeds`, edited by 1 to 4 mutations.
fn mutated(seeds: &'static [Vec<u8>], csv: bool) -> impl Strategy<Value = Vec<u8>> {
    (
        any::<Index>(),
        proptest::collection::vec(mutation(csv), 1..5),
    )
        .prop_map(move |(seed, muts)| {
            let mut bytes = seeds[seed.index(seeds.len())].clone();
            for m in &muts {
                apply(&mut bytes, m);
            }
            bytes
        })
}

/// One of `seeds` with 1 to 6 of its numbers replaced by others from `numbers` (numbers the
/// format accepts): the input still parses, mostly, so the value checks behind the parser see
/// extreme, tiny, boundary and (for TOML) non-finite values.
fn extreme_values(
    seeds: &'static [Vec<u8>],
    numbers: &'static [&'static str],
) -> impl Strategy<Value = Vec<u8>> {
    (
        any::<Index>(),
        proptest::collection::vec((any::<Index>(), proptest::sample::select(numbers)), 1..7),
    )
        .prop_map(move |(seed, edits)| {
            let mut bytes = seeds[seed.index(seeds.len())].clone();
            for (at, number) in edits {
                apply(&mut bytes, &Mutation::ReplaceNumber(at, number));
            }
            bytes
        })
}

/// Arbitrary input: raw bytes (mostly invalid UTF-8), arbitrary Unicode text, or text over the
/// characters the formats are made of (so that syntax is hit often).
fn arbitrary_bytes() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        2 => proptest::collection::vec(any::<u8>(), 0..2000),
        1 => any::<String>().prop_map(String::into_bytes),
        1 => "[a-z_0-9,.+\\-=\\[\\]{}\"'# \t\r\n]{0,400}".prop_map(String::into_bytes),
    ]
}

// -------------------------------------------------------------------------------------- checks

/// The library error carries a non-empty explanation.
fn check_error(e: &rockdem::Error) {
    let shown = e.to_string();
    assert!(!shown.trim().is_empty(), "empty error message: {e:?}");
    match e {
        rockdem::Error::Config { message, .. }
        | rockdem::Error::Specimen { message, .. }
        | rockdem::Error::Setup(message) => {
            assert!(!message.trim().is_empty(), "empty error detail: {e:?}");
        }
        rockdem::Error::InvalidParameter { field, allowed, .. } => {
            assert!(!field.trim().is_empty(), "error names no field: {e:?}");
            assert!(!allowed.trim().is_empty(), "error gives no range: {e:?}");
        }
        _ => {}
    }
}

/// Study config text: parse, and validate what parses.
fn check_config(bytes: &[u8]) {
    let text = String::from_utf8_lossy(bytes);
    let origin = "fuzz/study.toml";
    match RunConfig::from_toml(&text, origin) {
        Ok(cfg) => {
            if let Err(e) = cfg.validate() {
                check_error(&e);
            }
            for effect in &cfg.effects {
                assert!(!effect.kind().is_empty());
                let _ = effect.get().describe();
            }
        }
        Err(e) => {
            check_error(&e);
            assert!(
                e.to_string().contains(origin),
                "config error does not name the file: {e}"
            );
        }
    }
}

/// A study config file of any bytes: read it (relative `specimen_path` resolved), and validate.
fn check_config_file(bytes: &[u8]) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("study.toml");
    std::fs::write(&path, bytes).expect("write temp file");
    match RunConfig::read(&path) {
        Ok(cfg) => {
            if let Err(e) = cfg.validate() {
                check_error(&e);
            }
        }
        Err(e) => {
            check_error(&e);
            assert!(
                e.to_string().contains(&path.display().to_string()),
                "config error does not name the file: {e}"
            );
        }
    }
}

/// Sweep config text: parse, and expand (which validates every run) what parses.
fn check_sweep(bytes: &[u8]) {
    let text = String::from_utf8_lossy(bytes);
    let origin = "fuzz/sweep.toml";
    match rockdem::lab::sweep::parse(&text, origin) {
        Ok((base, spec)) => {
            if spec.values.len() <= 64 {
                match rockdem::lab::sweep::expand(&base, &spec, origin) {
                    Ok(jobs) => assert_eq!(jobs.len(), spec.values.len()),
                    Err(e) => check_error(&e),
                }
            }
        }
        Err(e) => check_error(&e),
    }
}

/// A measurement error explains itself and names the file it is about.
fn check_measured_error(e: &MeasuredError) {
    let shown = e.to_string();
    assert!(!e.message.trim().is_empty(), "empty message: {e:?}");
    assert!(
        !e.file.as_os_str().is_empty(),
        "error names no file: {shown}"
    );
    assert!(
        shown.contains(&e.file.display().to_string()),
        "message does not name the file: {shown}"
    );
}

/// What a successful read promises.
fn check_measurements(m: &Measurements) {
    for c in &m.curves {
        assert!(c.points.len() >= 3, "curve {} too short", c.test_id);
        assert!(c.confining_mpa.is_finite() && c.confining_mpa >= 0.0);
        assert!(
            c.points
                .iter()
                .all(|p| p.axial_strain.is_finite() && p.deviatoric_stress_mpa.is_finite())
        );
        let _ = c.derived_summary();
    }
    for s in &m.summary {
        assert!(s.confining_mpa.is_finite() && s.confining_mpa >= 0.0);
    }
    for s3 in m.confinements_mpa() {
        assert!(m.summary_at(s3).is_some(), "no summary at listed σ3 {s3}");
    }
}

/// Read one CSV file: the error must be about that very file.
fn check_measured_csv(bytes: &[u8]) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("fuzz.csv");
    std::fs::write(&path, bytes).expect("write temp file");
    match Measurements::read(&path) {
        Ok(m) => check_measurements(&m),
        Err(e) => {
            check_measured_error(&e);
            assert_eq!(e.file, path, "error about another file: {e}");
        }
    }
}

/// A directory with the CSV files the manifest seeds name.
fn manifest_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    let summary = read_repo("measurements/paper-3dp-experiment/summary.csv");
    std::fs::write(dir.path().join("summary.csv"), summary).expect("write summary");
    std::fs::write(dir.path().join("curves.csv"), CURVES).expect("write curves");
    std::fs::write(
        dir.path().join("other.csv"),
        CURVES.replace("T3", "U3").replace("T6", "U6"),
    )
    .expect("write curves");
    dir
}

/// Read a manifest written into `dir`, by its path and by the directory.
fn check_manifest_in(dir: &Path, bytes: &[u8]) {
    let manifest = dir.join(MANIFEST_NAME);
    // A new file rather than an overwrite: truncating is far slower on some file systems.
    let _ = std::fs::remove_file(&manifest);
    std::fs::write(&manifest, bytes).expect("write manifest");
    for target in [manifest.as_path(), dir] {
        match Measurements::read(target) {
            Ok(m) => check_measurements(&m),
            Err(e) => check_measured_error(&e),
        }
    }
}

/// Read a manifest (with valid CSVs next to it), by its path and by its directory.
fn check_manifest(bytes: &[u8]) {
    let dir = manifest_dir();
    check_manifest_in(dir.path(), bytes);
}

/// Read a directory holding two CSV files.
fn check_measured_dir(a: &[u8], b: &[u8]) {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("a.csv"), a).expect("write a");
    std::fs::write(dir.path().join("b.csv"), b).expect("write b");
    match Measurements::read(dir.path()) {
        Ok(m) => check_measurements(&m),
        Err(e) => {
            check_measured_error(&e);
            assert!(
                e.file.starts_with(dir.path()),
                "error about a file outside the directory: {e}"
            );
        }
    }
}

/// Read a sphere file.
fn check_spheres(bytes: &[u8]) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("spheres.csv");
    std::fs::write(&path, bytes).expect("write temp file");
    match Spheres::read_csv(&path) {
        Ok(s) => {
            assert!(!s.is_empty());
            assert_eq!(s.positions.len(), s.radii.len());
            assert!(s.positions.iter().all(|p| p.iter().all(|x| x.is_finite())));
            assert!(s.radii.iter().all(|&r| r > 0.0 && r <= 0.1));
        }
        Err(e) => {
            check_error(&e);
            assert!(
                e.to_string().contains(&path.display().to_string()),
                "sphere-file error does not name the file: {e}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------- properties

proptest! {
    // Failing inputs are kept as plain tests below rather than in a regressions file.
    #![proptest_config(ProptestConfig {
        cases: CASES,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn config_reader_survives_arbitrary_bytes(bytes in arbitrary_bytes()) {
        check_config(&bytes);
        check_config_file(&bytes);
    }

    #[test]
    fn config_reader_survives_mutated_configs(bytes in mutated(CONFIG_SEEDS.as_slice(), false)) {
        check_config(&bytes);
    }

    #[test]
    fn config_validation_survives_extreme_values(
        bytes in extreme_values(CONFIG_SEEDS.as_slice(), TOML_NUMBERS),
    ) {
        check_config(&bytes);
    }

    #[test]
    fn sweep_reader_survives_arbitrary_bytes(bytes in arbitrary_bytes()) {
        check_sweep(&bytes);
    }

    #[test]
    fn sweep_reader_survives_mutated_sweeps(bytes in mutated(SWEEP_SEEDS.as_slice(), false)) {
        check_sweep(&bytes);
    }

    #[test]
    fn sweep_expansion_survives_extreme_values(
        bytes in extreme_values(SWEEP_SEEDS.as_slice(), TOML_NUMBERS),
    ) {
        check_sweep(&bytes);
    }

    #[test]
    fn measured_csv_reader_survives_arbitrary_bytes(bytes in arbitrary_bytes()) {
        check_measured_csv(&bytes);
    }

    #[test]
    fn measured_csv_reader_survives_mutated_csvs(
        bytes in mutated(MEASURED_SEEDS.as_slice(), true),
    ) {
        check_measured_csv(&bytes);
    }

    #[test]
    fn measured_dir_reader_survives_mutated_csvs(
        a in mutated(MEASURED_SEEDS.as_slice(), true),
        b in mutated(MEASURED_SEEDS.as_slice(), true),
    ) {
        check_measured_dir(&a, &b);
    }

    #[test]
    fn measured_csv_reader_survives_extreme_values(
        bytes in extreme_values(MEASURED_SEEDS.as_slice(), CSV_NUMBERS),
    ) {
        check_measured_csv(&bytes);
    }

    #[test]
    fn measured_set_survives_extreme_values(
        curves in extreme_values(MATCHED_SET[0].as_slice(), CSV_NUMBERS),
        summary in extreme_values(MATCHED_SET[1].as_slice(), CSV_NUMBERS),
    ) {
        check_measured_dir(&curves, &summary);
    }

    #[test]
    fn manifest_reader_survives_arbitrary_bytes(bytes in arbitrary_bytes()) {
        check_manifest(&bytes);
    }

    #[test]
    fn manifest_reader_survives_mutated_manifests(
        bytes in mutated(MANIFEST_SEEDS.as_slice(), false),
    ) {
        check_manifest(&bytes);
    }

    #[test]
    fn sphere_reader_survives_arbitrary_bytes(bytes in arbitrary_bytes()) {
        check_spheres(&bytes);
    }

    #[test]
    fn sphere_reader_survives_mutated_sphere_files(
        bytes in mutated(SPHERE_SEEDS.as_slice(), true),
    ) {
        check_spheres(&bytes);
    }
}

// ------------------------------------------------------------------------------- fixed inputs

#[test]
fn seeds_are_valid_inputs() {
    for (k, s) in CONFIG_SEEDS.iter().enumerate() {
        let cfg = RunConfig::from_toml(std::str::from_utf8(s).unwrap(), "seed")
            .unwrap_or_else(|e| panic!("config seed {k}: {e}"));
        cfg.validate()
            .unwrap_or_else(|e| panic!("config seed {k}: {e}"));
    }
    let (base, spec) =
        rockdem::lab::sweep::parse(std::str::from_utf8(&SWEEP_SEEDS[0]).unwrap(), "seed")
            .expect("sweep seed parses");
    rockdem::lab::sweep::expand(&base, &spec, "seed").expect("sweep seed expands");
    for k in [0, 1, 2, 5, 6] {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("seed.csv");
        std::fs::write(&path, &MEASURED_SEEDS[k]).unwrap();
        Measurements::read(&path).unwrap_or_else(|e| panic!("measured seed {k}: {e}"));
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("a.csv"), &MATCHED_SET[0][0]).unwrap();
    std::fs::write(dir.path().join("b.csv"), &MATCHED_SET[1][0]).unwrap();
    let set = Measurements::read(dir.path()).unwrap_or_else(|e| panic!("matched set: {e}"));
    assert_eq!((set.curves.len(), set.summary.len()), (2, 2));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("spheres.csv");
    std::fs::write(&path, &SPHERE_SEEDS[0]).unwrap();
    assert_eq!(Spheres::read_csv(&path).unwrap().len(), 199);
}

#[test]
fn readers_survive_deep_nesting() {
    let deep = 100_000;
    for text in [
        format!("name = {}", "[".repeat(deep)),
        format!("name = {}", "{a = ".repeat(deep)),
        format!("{}\n", "[a".repeat(deep)),
        format!("[sweep]\nvalues = {}", "[".repeat(deep)),
    ] {
        check_config(text.as_bytes());
        check_sweep(text.as_bytes());
        check_manifest(text.as_bytes());
    }
}

#[test]
fn readers_survive_empty_and_whitespace_inputs() {
    for text in [
        "",
        "\n",
        "\r\n",
        " ",
        "\u{feff}",
        "#",
        "\0",
        ",",
        "\"",
        "\u{feff}\r\n#\n,\n",
    ] {
        check_config(text.as_bytes());
        check_sweep(text.as_bytes());
        check_measured_csv(text.as_bytes());
        check_manifest(text.as_bytes());
        check_spheres(text.as_bytes());
    }
}

#[test]
fn manifest_errors_survive_multibyte_characters_anywhere() {
    // Error positions are byte offsets into the manifest: a character of several bytes at any
    // place must not make the reader slice through it.
    let dir = manifest_dir();
    for seed in MANIFEST_SEEDS.iter() {
        let text = std::str::from_utf8(seed).expect("manifest seeds are UTF-8");
        for c in ['é', 'µ', '日', '\u{2028}', '\u{feff}', '\u{10ffff}'] {
            for (at, _) in text.char_indices() {
                let mut inserted = text.to_string();
                inserted.insert(at, c);
                check_manifest_in(dir.path(), inserted.as_bytes());
                let mut replaced = text.to_string();
                let len = replaced[at..].chars().next().map_or(0, char::len_utf8);
                replaced.replace_range(at..at + len, c.encode_utf8(&mut [0; 4]));
                check_manifest_in(dir.path(), replaced.as_bytes());
            }
        }
    }
}
