//! Specimen files: sphere centres and radii in metres, CSV with the header `x,y,z,radius`
//! (the format YADE and LIGGGHTS decks read too). Readers report the file and line of any problem.

use crate::engine::V3;
use crate::error::{Error, Result};
use std::path::Path;

/// A set of spheres.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Spheres {
    /// Centres [m].
    pub positions: Vec<V3>,
    /// Radii [m].
    pub radii: Vec<f64>,
}

impl Spheres {
    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.radii.len()
    }

    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.radii.is_empty()
    }

    /// Read a CSV specimen file (`x,y,z,radius` header; metres).
    pub fn read_csv(path: &Path) -> Result<Self> {
        read_csv_with_lines(path).map(|(s, _)| s)
    }

    /// Write the CSV file atomically (temporary file in the same folder, then rename).
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        let mut out = String::with_capacity(self.len() * 80);
        out.push_str("x,y,z,radius\n");
        for (x, r) in self.positions.iter().zip(&self.radii) {
            out.push_str(&format!("{:e},{:e},{:e},{:e}\n", x[0], x[1], x[2], r));
        }
        write_atomic(path, out.as_bytes())
    }

    /// Reorder spheres along cells of edge `cell` [m] (z-major, then y, then x), so that neighbours
    /// are close in memory. Returns the permutation applied (new index → old index).
    pub fn sort_spatially(&mut self, cell: f64) -> Vec<usize> {
        let lo = self
            .positions
            .iter()
            .fold(V3::repeat(f64::INFINITY), |a, p| a.inf(p));
        let key = |p: &V3| -> (i64, i64, i64) {
            let c = (p - lo) / cell;
            (
                c[2].floor() as i64,
                c[1].floor() as i64,
                c[0].floor() as i64,
            )
        };
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by_key(|&k| (key(&self.positions[k]), k));
        self.positions = order.iter().map(|&k| self.positions[k]).collect();
        self.radii = order.iter().map(|&k| self.radii[k]).collect();
        order
    }
}

/// Read a CSV specimen file (`x,y,z,radius` header; metres) as [`Spheres::read_csv`] does, and
/// return with it the 1-based physical line of the file each sphere was read from (comment and
/// blank lines counted), so later checks can point at the line to fix.
pub fn read_csv_with_lines(path: &Path) -> Result<(Spheres, Vec<u64>)> {
    let err = |m: String| Error::Specimen {
        path: path.display().to_string(),
        message: m,
    };
    let text = std::fs::read_to_string(path).map_err(|e| {
        err(format!(
            "cannot read it ({e}); give the path of a CSV file with header x,y,z,radius"
        ))
    })?;
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let headers = rdr
        .headers()
        .map_err(|e| err(format!("bad header: {e}")))?
        .clone();
    let want = ["x", "y", "z", "radius"];
    let cols: Vec<usize> = want
        .iter()
        .map(|w| {
            headers.iter().position(|h| h == *w).ok_or_else(|| {
                err(format!(
                    "line 1: missing column `{w}` (header must contain x,y,z,radius in metres; found {:?})",
                    headers.iter().collect::<Vec<_>>()
                ))
            })
        })
        .collect::<Result<_>>()?;
    let mut s = Spheres::default();
    let mut lines = Vec::new();
    let mut counter = LineCounter::default();
    for (k, rec) in rdr.records().enumerate() {
        let pos = match &rec {
            Ok(r) => r.position().cloned(),
            Err(e) => e.position().cloned(),
        };
        let line = pos
            .map(|p| counter.line_of(text.as_bytes(), p.byte()))
            .unwrap_or(k as u64 + 2);
        let rec = rec.map_err(|e| err(format!("line {line}: {e}")))?;
        let mut v = [0.0; 4];
        for (c, &col) in cols.iter().enumerate() {
            let field = rec.get(col).unwrap_or("");
            v[c] = field.parse::<f64>().map_err(|_| {
                err(format!(
                    "line {line}, column `{}`: `{field}` is not a number",
                    want[c]
                ))
            })?;
            if !v[c].is_finite() {
                return Err(err(format!(
                    "line {line}, column `{}`: value is not finite",
                    want[c]
                )));
            }
        }
        if v[3] <= 0.0 {
            return Err(err(format!(
                "line {line}, column `radius`: {} m must be > 0",
                v[3]
            )));
        }
        if v[3] > 0.1 {
            return Err(err(format!(
                "line {line}, column `radius`: {} m is larger than 10 cm; the file must be in metres",
                v[3]
            )));
        }
        s.positions.push(V3::new(v[0], v[1], v[2]));
        s.radii.push(v[3]);
        lines.push(line);
    }
    if s.is_empty() {
        return Err(err("no spheres in the file".into()));
    }
    Ok((s, lines))
}

/// 1-based physical line of the records of a CSV text, queried in increasing byte order.
///
/// The csv reader reports each record at the byte where it started reading it, before the blank
/// and `#` comment lines it skips, and its line count leaves those lines out; the line is therefore
/// counted here from the text: line terminators are `\n`, `\r\n` and a lone `\r`, as for the reader.
#[derive(Default)]
struct LineCounter {
    byte: usize,
    line: u64,
}

impl LineCounter {
    /// Line of the first byte of the record the reader reports at `byte` of `text`.
    fn line_of(&mut self, text: &[u8], byte: u64) -> u64 {
        let mut b = usize::try_from(byte).unwrap_or(usize::MAX).min(text.len());
        // Skip what the reader skips before the record: line terminators and comment lines.
        loop {
            match text.get(b) {
                Some(b'\r' | b'\n') => b += 1,
                Some(b'#') => {
                    while text.get(b).is_some_and(|c| !matches!(c, b'\r' | b'\n')) {
                        b += 1;
                    }
                }
                _ => break,
            }
        }
        if self.line == 0 || b < self.byte {
            *self = Self { byte: 0, line: 1 };
        }
        while self.byte < b {
            match text[self.byte] {
                b'\n' => self.line += 1,
                b'\r' if text.get(self.byte + 1) != Some(&b'\n') => self.line += 1,
                _ => {}
            }
            self.byte += 1;
        }
        self.line
    }
}

/// Write `bytes` to `path` through a temporary file in the same directory and an atomic rename, so
/// an interrupted run never leaves a half-written file. The file gets the permissions of one
/// made by `File::create` (read-write for all, less the umask), not the temporary file's
/// owner-only ones.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let io = |e: std::io::Error| Error::Io {
        path: path.display().to_string(),
        source: e,
    };
    let mut builder = tempfile::Builder::new();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(io)?;
    tmp.write_all(bytes).map_err(io)?;
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    /// A written result is as readable as any file the user creates: the same mode as
    /// `File::create` gives in the same folder (the umask applies to both).
    #[cfg(unix)]
    #[test]
    fn atomic_writes_get_the_permissions_of_a_created_file() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let (made, written) = (dir.path().join("made"), dir.path().join("written"));
        std::fs::File::create(&made).unwrap();
        super::write_atomic(&written, b"x").unwrap();
        let mode = |p: &std::path::Path| p.metadata().unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&written), mode(&made));
    }
}
