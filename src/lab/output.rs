//! Result files. Every file is written through [`crate::lab::specimen::write_atomic`] (temporary file,
//! then rename), and a folder of results is assembled apart and moved into place only when complete
//! (`rockdem run`: [`crate::lab::run_dir`]; reports: [`StagedDir`]), so an interrupted run never leaves
//! partial results where complete ones are expected.
//!
//! - `curve.csv`: one row per recorded point, columns named with units (see [`CURVE_HEADER`]);
//! - `cracks.csv`: every bond break (step, time, position, normal, mode, bond radius, forces);
//! - VTK legacy ASCII files for ParaView: particles (radius, velocity, force), intact bonds as lines
//!   (normal force), cracks as 12-sided discs of the bond radius normal to the bond axis (mode:
//!   1 = tensile, 2 = shear).

use crate::engine::laws::BreakMode;
use crate::engine::step::BondBreak;
use crate::engine::{Simulation, V3};
use crate::error::{Error, Result};
use crate::lab::curve::CurvePoint;
use crate::lab::specimen::write_atomic;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Header of `curve.csv`.
pub const CURVE_HEADER: &str = "step,time_s,axial_strain,lateral_strain,volumetric_strain,deviatoric_stress_mpa,axial_stress_mpa,confining_stress_mpa,cracks_tensile,cracks_shear,unbalanced_force_ratio";

/// Write `curve.csv`.
pub fn write_curve(path: &Path, curve: &[CurvePoint]) -> Result<()> {
    let mut s = String::with_capacity(curve.len() * 120);
    s.push_str(CURVE_HEADER);
    s.push('\n');
    for c in curve {
        let _ = writeln!(
            s,
            "{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{:e}",
            c.step,
            c.time_s,
            c.axial_strain,
            c.lateral_strain,
            c.volumetric_strain,
            c.deviatoric_stress_mpa,
            c.axial_stress_mpa,
            c.confining_stress_mpa,
            c.cracks_tensile,
            c.cracks_shear,
            c.unbalanced_force_ratio
        );
    }
    write_atomic(path, s.as_bytes())
}

/// Write `cracks.csv` (all breaks, including any during consolidation: see the `phase` column).
pub fn write_cracks(path: &Path, breaks: &[BondBreak], loading_from: usize) -> Result<()> {
    let mut s = String::from(
        "step,time_s,phase,bond_id,particle_i,particle_j,x_m,y_m,z_m,normal_x,normal_y,normal_z,mode,bond_radius_m,normal_force_n,shear_force_n,bending_moment_nm,twisting_moment_nm,max_normal_stress_pa,max_shear_stress_pa\n",
    );
    for (k, b) in breaks.iter().enumerate() {
        let phase = if k >= loading_from {
            "loading"
        } else {
            "consolidation"
        };
        let mode = match b.mode {
            BreakMode::Tensile => "tensile",
            BreakMode::Shear => "shear",
        };
        let _ = writeln!(
            s,
            "{},{:e},{phase},{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{mode},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
            b.step,
            b.time_s,
            b.bond_id,
            b.particle_i,
            b.particle_j,
            b.position[0],
            b.position[1],
            b.position[2],
            b.normal[0],
            b.normal[1],
            b.normal[2],
            b.bond_radius_m,
            b.normal_force_n,
            b.shear_force_n,
            b.bending_moment_nm,
            b.twisting_moment_nm,
            b.max_normal_stress_pa,
            b.max_shear_stress_pa
        );
    }
    write_atomic(path, s.as_bytes())
}

fn vtk_points(s: &mut String, pts: impl ExactSizeIterator<Item = V3>) {
    let _ = writeln!(s, "POINTS {} double", pts.len());
    for p in pts {
        let _ = writeln!(s, "{:e} {:e} {:e}", p[0], p[1], p[2]);
    }
}

/// Write `particles_<tag>.vtk`, `bonds_<tag>.vtk` and `cracks_<tag>.vtk` into `dir`.
pub fn write_vtk(dir: &Path, tag: &str, sim: &Simulation) -> Result<()> {
    let p = &sim.particles;
    let n = p.len();
    let mut s =
        String::from("# vtk DataFile Version 3.0\nrockdem particles\nASCII\nDATASET POLYDATA\n");
    vtk_points(&mut s, p.position.iter().copied());
    let _ = writeln!(s, "VERTICES {} {}", n, 2 * n);
    for k in 0..n {
        let _ = writeln!(s, "1 {k}");
    }
    let _ = writeln!(
        s,
        "POINT_DATA {n}\nSCALARS radius_m double 1\nLOOKUP_TABLE default"
    );
    for r in &p.radius {
        let _ = writeln!(s, "{r:e}");
    }
    for (name, v) in [("velocity_m_s", &p.velocity), ("force_n", &p.force)] {
        let _ = writeln!(s, "VECTORS {name} double");
        for x in v.iter() {
            let _ = writeln!(s, "{:e} {:e} {:e}", x[0], x[1], x[2]);
        }
    }
    write_atomic(&dir.join(format!("particles_{tag}.vtk")), s.as_bytes())?;

    let bonds: Vec<_> = sim.bonds.bonds().iter().filter(|b| !b.broken).collect();
    let mut s =
        String::from("# vtk DataFile Version 3.0\nrockdem bonds\nASCII\nDATASET POLYDATA\n");
    vtk_points(&mut s, p.position.iter().copied());
    let _ = writeln!(s, "LINES {} {}", bonds.len(), 3 * bonds.len());
    for b in &bonds {
        let _ = writeln!(s, "2 {} {}", b.i, b.j);
    }
    let _ = writeln!(
        s,
        "CELL_DATA {}\nSCALARS normal_force_n double 1\nLOOKUP_TABLE default",
        bonds.len()
    );
    for b in &bonds {
        let _ = writeln!(s, "{:e}", b.state.normal_force);
    }
    write_atomic(&dir.join(format!("bonds_{tag}.vtk")), s.as_bytes())?;

    const SIDES: usize = 12;
    let cracks = &sim.breaks;
    let mut pts = Vec::with_capacity(cracks.len() * SIDES);
    for c in cracks {
        let n = V3::from(c.normal);
        let a = if n[0].abs() < 0.9 { V3::x() } else { V3::y() };
        let u = n.cross(&a).normalize();
        let w = n.cross(&u);
        for k in 0..SIDES {
            let t = 2.0 * std::f64::consts::PI * k as f64 / SIDES as f64;
            pts.push(V3::from(c.position) + (u * t.cos() + w * t.sin()) * c.bond_radius_m);
        }
    }
    let mut s =
        String::from("# vtk DataFile Version 3.0\nrockdem cracks\nASCII\nDATASET POLYDATA\n");
    vtk_points(&mut s, pts.into_iter());
    let _ = writeln!(
        s,
        "POLYGONS {} {}",
        cracks.len(),
        cracks.len() * (SIDES + 1)
    );
    for k in 0..cracks.len() {
        let ids: Vec<String> = (0..SIDES).map(|m| (k * SIDES + m).to_string()).collect();
        let _ = writeln!(s, "{SIDES} {}", ids.join(" "));
    }
    let _ = writeln!(
        s,
        "CELL_DATA {}\nSCALARS mode int 1\nLOOKUP_TABLE default",
        cracks.len()
    );
    for c in cracks {
        let _ = writeln!(s, "{}", if c.mode == BreakMode::Tensile { 1 } else { 2 });
    }
    write_atomic(&dir.join(format!("cracks_{tag}.vtk")), s.as_bytes())
}

/// A results folder assembled under a hidden temporary name next to its final place and moved
/// there by [`StagedDir::commit`]. Dropped without commit, it is deleted.
#[derive(Debug)]
pub struct StagedDir {
    tmp: Option<tempfile::TempDir>,
    target: PathBuf,
}

impl StagedDir {
    /// Stage `target` for `command`. Fails, before any work, if `target` is a file, a folder
    /// rockdem did not write ([`crate::lab::run_dir`]), or exists and `overwrite` is false.
    pub fn new(target: &Path, overwrite: bool) -> Result<Self> {
        Self::for_command(target, overwrite, "reproduce")
    }

    /// [`StagedDir::new`] with the command named in the folder's marker.
    pub fn for_command(target: &Path, overwrite: bool, command: &str) -> Result<Self> {
        use crate::lab::run_dir::{Existing, inspect};
        match inspect(target)? {
            Existing::Absent | Existing::EmptyFolder => {}
            Existing::Ours(_) if overwrite => {}
            Existing::Ours(_) => {
                return Err(Error::Setup(format!(
                    "output folder {} already exists; choose another --out or pass --overwrite",
                    target.display()
                )));
            }
        }
        let parent = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).map_err(|e| Error::Io {
            path: parent.display().to_string(),
            source: e,
        })?;
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let tmp = tempfile::Builder::new()
            .prefix(&format!(".{name}.partial-"))
            .tempdir_in(parent)
            .map_err(|e| Error::Io {
                path: parent.display().to_string(),
                source: e,
            })?;
        let mut marker = crate::lab::run_dir::new_marker(command, &name);
        marker.complete_key = Some("complete".into());
        crate::lab::run_dir::write_marker(tmp.path(), &marker)?;
        Ok(Self {
            tmp: Some(tmp),
            target: target.to_path_buf(),
        })
    }

    /// Path to write into.
    pub fn path(&self) -> &Path {
        self.tmp.as_ref().expect("not committed").path()
    }

    /// Move the staged folder to its target. An old folder is first moved into a hidden
    /// temporary folder beside it and removed only after the new one is in place.
    pub fn commit(mut self) -> Result<PathBuf> {
        let tmp = self.tmp.take().expect("not committed");
        let io = |e: std::io::Error, p: &Path| Error::Io {
            path: p.display().to_string(),
            source: e,
        };
        if self.target.exists() {
            let parent = tmp.path().parent().unwrap_or(Path::new(".")).to_path_buf();
            let aside = tempfile::Builder::new()
                .prefix(".rockdem-old-")
                .tempdir_in(&parent)
                .map_err(|e| io(e, &parent))?;
            let old = aside.path().join("old");
            std::fs::rename(&self.target, &old).map_err(|e| io(e, &self.target))?;
            let tmp = tmp.keep();
            if let Err(e) = std::fs::rename(&tmp, &self.target) {
                // Put the old folder back: nothing is lost.
                let _ = std::fs::rename(&old, &self.target);
                return Err(io(e, &tmp));
            }
            drop(aside);
        } else {
            let tmp = tmp.keep();
            std::fs::rename(&tmp, &self.target).map_err(|e| io(e, &tmp))?;
        }
        Ok(self.target.clone())
    }
}
