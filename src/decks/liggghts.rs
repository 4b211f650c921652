//! LIGGGHTS-PUBLIC 3.8.0 deck: the **unbonded** (granular) triaxial test of the same specimen
//! (`material.bonded = false` in rockdem). LIGGGHTS-PUBLIC has no bonded-particle model
//! (`atom_style bond/gran`, `cohesion bond` and `bond_style` are absent from the Debian build), so
//! this deck checks rockdem's linear contact, friction, walls, servo and protocol — not bonds or
//! cracks.
//!
//! **Mapping**
//! - contact `pair_style gran model hooke/stiffness tangential history` (no rolling friction, no
//!   cohesion): kn, kt per atom-type pair. One atom type per size class (`size_classes` classes of
//!   equal count by radius; a monodisperse HPM is one class, exact) plus one wall type; each class
//!   pair gets the mean of rockdem's kn = πr²E*/(R1+R2) ([`assign::sphere_contact`]) over the
//!   specimen's near-contact pairs in that class pair, kt = kn/κ*; wall pairs the class mean of
//!   kn = πRE* ([`assign::wall_contact`]); friction μ (particles), μ_w (walls);
//! - masses from each sphere's own diameter and density (exact);
//! - platens: two square STL meshes; lateral boundary: `staves` planar STL staves forming a polygon
//!   of apothem R; every mesh is moved by `move/mesh linear/variable` with rockdem's servo law
//!   evaluated in the input script (one radial speed for all staves: a rigid polygonal sleeve, as
//!   rockdem's rigid cylinder); the servo stiffness sum is rockdem's Σkn of the touching contacts,
//!   found from the per-atom wall forces (`store_force yes`). LIGGGHTS' own
//!   `mesh/surface/stress/servo` is not used: it drives each mesh with its own PID on a force (gain
//!   ∝ 1/target), so 24 staves would move independently (a segmented membrane, not rockdem's rigid
//!   sleeve), and a servo mesh cannot take a `move/mesh` for the loading phase;
//! - loading: both platens at ½·ε̇·H₀, as rockdem.
//!
//! **What LIGGGHTS cannot check** (stated in every deck header and crossval report):
//! bonds and bond breakage (no bond model), crack counts and types; Cundall local damping (absent in
//! LIGGGHTS-PUBLIC: contact viscous damping with critical ratio ζ = α/π is used instead — the same
//! energy loss per cycle for a linear oscillator — so dynamics differ, quasi-static results should
//! not); the unbalanced-force-ratio part of the consolidation criterion (no such quantity in an
//! input script: consolidation ends on the stress criterion alone); exact per-pair stiffness for a
//! continuous size distribution (per-class means); the Coulomb limit uses |Fn| including the damping
//! force; the sleeve is a polygon.

use super::{Deck, DeckEngine, DeckFile, DeckSetup, comment_block, header_common, meta_file, num};
use crate::bail;
use crate::engine::assign;
use crate::error::Result;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt::Write as _;

/// LIGGGHTS deck and run options (`[crossval.liggghts]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LiggghtsOptions {
    /// Executable.
    pub command: String,
    /// Size classes (atom types) for a graded specimen (1 for a monodisperse one).
    pub size_classes: usize,
    /// Planar staves of the lateral boundary.
    pub staves: usize,
    /// Critical damping ratio ζ of the contact viscous damping; default: α/π with α rockdem's local
    /// damping (same energy loss per cycle of a linear oscillator).
    pub damping_ratio: Option<f64>,
}

impl Default for LiggghtsOptions {
    fn default() -> Self {
        Self {
            command: "liggghts".into(),
            size_classes: 6,
            staves: 24,
            damping_ratio: None,
        }
    }
}

impl LiggghtsOptions {
    /// Check ranges.
    pub fn validate(&self) -> Result<()> {
        if !(1..=16).contains(&self.size_classes) {
            bail!(
                "crossval.liggghts.size_classes must be 1..16, got {}",
                self.size_classes
            );
        }
        if !(8..=96).contains(&self.staves) {
            bail!(
                "crossval.liggghts.staves must be 8..96, got {}",
                self.staves
            );
        }
        if let Some(z) = self.damping_ratio
            && !(z.is_finite() && (0.0..=1.0).contains(&z))
        {
            bail!("crossval.liggghts.damping_ratio must be in [0, 1], got {z}");
        }
        Ok(())
    }
}

/// Size classes: class index (0-based) of every sphere and the classes' radius ranges.
#[derive(Debug, Clone, PartialEq)]
pub struct SizeClasses {
    /// Class of each sphere.
    pub of: Vec<usize>,
    /// Smallest and largest radius per class [m].
    pub range: Vec<(f64, f64)>,
}

/// Equal-count classes by radius (ties kept together; fewer classes if radii repeat).
pub fn size_classes(radii: &[f64], n: usize) -> SizeClasses {
    let mut order: Vec<usize> = (0..radii.len()).collect();
    order.sort_by(|&a, &b| radii[a].total_cmp(&radii[b]).then(a.cmp(&b)));
    let mut of = vec![0; radii.len()];
    let mut range: Vec<(f64, f64)> = Vec::new();
    let total = radii.len();
    let mut class = 0usize;
    let mut start = 0usize;
    while start < total {
        let target_end = ((class + 1) * total).div_ceil(n.max(1)).max(start + 1);
        let mut end = target_end.min(total);
        // keep equal radii in one class
        while end < total && radii[order[end]] == radii[order[end - 1]] {
            end += 1;
        }
        let lo = radii[order[start]];
        let hi = radii[order[end - 1]];
        for &k in &order[start..end] {
            of[k] = range.len();
        }
        range.push((lo, hi));
        class += 1;
        start = end;
    }
    SizeClasses { of, range }
}

/// Per-type-pair tables of the deck (types 1..=n for classes, n+1 for walls), row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct PairTables {
    /// Number of atom types (classes + 1).
    pub types: usize,
    /// kn [N/m].
    pub kn: Vec<f64>,
    /// kt [N/m].
    pub kt: Vec<f64>,
    /// gamman_abs [N·s/m].
    pub gn: Vec<f64>,
    /// gammat_abs [N·s/m].
    pub gt: Vec<f64>,
    /// Friction coefficient.
    pub mu: Vec<f64>,
    /// Wall kn per class [N/m] (the last column), for the servo stiffness sums.
    pub kn_wall: Vec<f64>,
}

/// Build the type-pair tables from rockdem's contact constants.
pub fn pair_tables(s: &DeckSetup<'_>, cls: &SizeClasses, zeta: f64) -> PairTables {
    let m = s.material;
    let r = &s.specimen.spheres.radii;
    let n = cls.range.len();
    let t = n + 1;
    let mut sum = vec![0.0; n * n];
    let mut cnt = vec![0usize; n * n];
    for &(i, j) in s.specimen.bonds {
        let (i, j) = (i as usize, j as usize);
        let (a, b) = (cls.of[i], cls.of[j]);
        let k = assign::sphere_contact(m, r[i], r[j]).kn;
        sum[a * n + b] += k;
        cnt[a * n + b] += 1;
        if a != b {
            sum[b * n + a] += k;
            cnt[b * n + a] += 1;
        }
    }
    let mut rmean = vec![0.0; n];
    let mut mass = vec![0.0; n];
    let mut kwall = vec![0.0; n];
    let mut count = vec![0usize; n];
    for (k, &rk) in r.iter().enumerate() {
        let c = cls.of[k];
        rmean[c] += rk;
        mass[c] += 4.0 / 3.0 * PI * rk.powi(3) * m.density;
        kwall[c] += assign::wall_contact(m, rk).kn;
        count[c] += 1;
    }
    for c in 0..n {
        let q = count[c].max(1) as f64;
        rmean[c] /= q;
        mass[c] /= q;
        kwall[c] /= q;
    }
    let idx = |a: usize, b: usize| a * t + b;
    let mut kn = vec![0.0; t * t];
    let mut mu = vec![0.0; t * t];
    let mut mstar = vec![0.0; t * t];
    for a in 0..n {
        for b in 0..n {
            kn[idx(a, b)] = if cnt[a * n + b] > 0 {
                sum[a * n + b] / cnt[a * n + b] as f64
            } else {
                assign::sphere_contact(m, rmean[a], rmean[b]).kn
            };
            mu[idx(a, b)] = m.friction;
            mstar[idx(a, b)] = mass[a] * mass[b] / (mass[a] + mass[b]);
        }
        for (p, q) in [(a, n), (n, a)] {
            kn[idx(p, q)] = kwall[a];
            mu[idx(p, q)] = m.wall_friction;
            mstar[idx(p, q)] = mass[a];
        }
    }
    // wall-wall: never in contact; any positive value
    kn[idx(n, n)] = kwall.iter().cloned().fold(0.0, f64::max);
    mstar[idx(n, n)] = mass.iter().cloned().fold(0.0, f64::max);
    let kt: Vec<f64> = kn.iter().map(|k| k / m.contact_stiffness_ratio).collect();
    // Particle pairs: gamma = 2 zeta sqrt(m* k). Wall pairs: undamped, as rockdem's wall contacts; a
    // viscous wall force proportional to the wall speed would enter the measured wall stress and
    // turn the servo into a bang-bang oscillator (loop gain N gamma / A x servo gain > 1).
    let damp = |k: &[f64]| -> Vec<f64> {
        k.iter()
            .zip(&mstar)
            .enumerate()
            .map(|(e, (k, ms))| {
                if e / t == n || e % t == n {
                    0.0
                } else {
                    2.0 * zeta * (ms * k).sqrt()
                }
            })
            .collect()
    };
    let gn = damp(&kn);
    let gt = damp(&kt);
    PairTables {
        types: t,
        kn,
        kt,
        gn,
        gt,
        mu,
        kn_wall: kwall,
    }
}

/// ASCII STL of triangles.
fn stl(name: &str, tris: &[[[f64; 3]; 3]]) -> String {
    let mut o = format!("solid {name}\n");
    for t in tris {
        let u = [t[1][0] - t[0][0], t[1][1] - t[0][1], t[1][2] - t[0][2]];
        let v = [t[2][0] - t[0][0], t[2][1] - t[0][1], t[2][2] - t[0][2]];
        let mut nrm = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        let l = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
        for c in &mut nrm {
            *c /= l;
        }
        let _ = writeln!(
            o,
            " facet normal {:.9e} {:.9e} {:.9e}\n  outer loop",
            nrm[0], nrm[1], nrm[2]
        );
        for p in t {
            let _ = writeln!(o, "   vertex {:.12e} {:.12e} {:.12e}", p[0], p[1], p[2]);
        }
        o.push_str("  endloop\n endfacet\n");
    }
    let _ = writeln!(o, "endsolid {name}");
    o
}

/// `spheres.data` (LIGGGHTS `read_data`, atom style granular: id type diameter density x y z).
fn data_file(s: &DeckSetup<'_>, cls: &SizeClasses, types: usize) -> String {
    let sp = &s.specimen.spheres;
    let rc = 0.5 * s.specimen.diameter_m;
    let h = s.specimen.height_m;
    let mut o = String::with_capacity(sp.len() * 100 + 400);
    let _ = writeln!(
        o,
        "LIGGGHTS data file written by rockdem {} (deck {}): {} spheres, types 1-{} size classes, {} walls",
        env!("CARGO_PKG_VERSION"),
        s.name,
        sp.len(),
        types - 1,
        types
    );
    let _ = writeln!(o);
    let _ = writeln!(o, "{} atoms", sp.len());
    let _ = writeln!(o, "{types} atom types");
    let _ = writeln!(o);
    let _ = writeln!(o, "{:e} {:e} xlo xhi", -1.6 * rc, 1.6 * rc);
    let _ = writeln!(o, "{:e} {:e} ylo yhi", -1.6 * rc, 1.6 * rc);
    let _ = writeln!(o, "{:e} {:e} zlo zhi", -0.3 * h, 1.3 * h);
    let _ = writeln!(o);
    let _ = writeln!(o, "Atoms");
    let _ = writeln!(o);
    for (k, (x, r)) in sp.positions.iter().zip(&sp.radii).enumerate() {
        let _ = writeln!(
            o,
            "{} {} {:e} {:e} {:e} {:e} {:e}",
            k + 1,
            cls.of[k] + 1,
            2.0 * r,
            s.material.density,
            x[0],
            x[1],
            x[2]
        );
    }
    o
}

/// The deck script template, rendered with [`super::render`] from a [`ScriptContext`].
pub const TEMPLATE: &str = include_str!("liggghts_triax.in");

/// A mesh of the deck: fix id, STL file, reference point (formatted).
#[derive(Serialize)]
struct MeshRef {
    id: String,
    file: String,
    x: String,
    y: String,
    z: String,
}

/// A lateral stave: two-digit index and outward normal (cos, sin), formatted.
#[derive(Serialize)]
struct Stave {
    k: String,
    c: String,
    s: String,
}

/// Type-pair tables, one string of formatted numbers per row.
#[derive(Serialize)]
struct TableRows {
    kn: Vec<String>,
    kt: Vec<String>,
    gn: Vec<String>,
    gt: Vec<String>,
    mu: Vec<String>,
}

/// Everything the script template uses; every number is formatted here.
#[derive(Serialize)]
struct ScriptContext {
    header: String,
    command: String,
    types: usize,
    zeta: String,
    local_damping: String,
    size_classes: Vec<String>,
    dt: String,
    sigma3: String,
    rate: String,
    maxstrain: String,
    drop: String,
    window: String,
    tol: String,
    alpha: String,
    vmax: String,
    nrec: u64,
    skin: String,
    tables: TableRows,
    meshes: Vec<MeshRef>,
    mesh_ids: String,
    n_tan: String,
    two_n_tan: String,
    stave_force_sum: String,
    wall_stiffness_by_type: String,
    staves: Vec<Stave>,
    max_checks: u64,
    consolidation_max_steps: u64,
    curve_header: &'static str,
}

fn rows(t: usize, v: &[f64]) -> Vec<String> {
    v.chunks(t)
        .map(|row| row.iter().map(|x| num(*x)).collect::<Vec<_>>().join(" "))
        .collect()
}

/// The platen and stave meshes: STL files and their fix ids with reference points, and the
/// staves' outward normals (cos θ, sin θ).
fn meshes(rc: f64, h: f64, nst: usize) -> (Vec<DeckFile>, Vec<MeshRef>, Vec<(f64, f64)>) {
    let half = 1.4 * rc;
    let plate = |z: f64, up: bool| -> Vec<[[f64; 3]; 3]> {
        let (a, b, c, d) = (
            [-half, -half, z],
            [half, -half, z],
            [half, half, z],
            [-half, half, z],
        );
        if up {
            vec![[a, b, c], [a, c, d]]
        } else {
            vec![[a, c, b], [a, d, c]]
        }
    };
    let mesh = |id: String, file: String, p: [f64; 3]| MeshRef {
        id,
        file,
        x: num(p[0]),
        y: num(p[1]),
        z: num(p[2]),
    };
    let mut refs = vec![
        mesh("m_bot".into(), "mesh_bottom.stl".into(), [0.0, 0.0, 0.0]),
        mesh("m_top".into(), "mesh_top.stl".into(), [0.0, 0.0, h]),
    ];
    let mut files = vec![
        DeckFile {
            name: "mesh_bottom.stl".into(),
            text: stl("bottom", &plate(0.0, true)),
            data: false,
        },
        DeckFile {
            name: "mesh_top.stl".into(),
            text: stl("top", &plate(h, false)),
            data: false,
        },
    ];
    let (zlo, zhi) = (-0.25 * h, 1.25 * h);
    let halfw = 1.1 * rc * (PI / nst as f64).tan(); // 10 % wider than the polygon side
    let mut dirs = Vec::new();
    for k in 0..nst {
        let th = 2.0 * PI * k as f64 / nst as f64;
        let (c, sn) = (th.cos(), th.sin());
        dirs.push((c, sn));
        // plane x·e = rc, tangent t = (-s, c)
        let p = |w: f64, z: f64| [rc * c - w * sn, rc * sn + w * c, z];
        let tris = vec![
            [p(-halfw, zlo), p(halfw, zlo), p(halfw, zhi)],
            [p(-halfw, zlo), p(halfw, zhi), p(-halfw, zhi)],
        ];
        let name = format!("mesh_stave_{k:02}.stl");
        files.push(DeckFile {
            name: name.clone(),
            text: stl(&format!("stave_{k:02}"), &tris),
            data: false,
        });
        refs.push(mesh(format!("m_s{k:02}"), name, [rc * c, rc * sn, 0.5 * h]));
    }
    (files, refs, dirs)
}

/// The LIGGGHTS deck for this setup (unbonded material).
pub fn deck(s: &DeckSetup<'_>, o: &LiggghtsOptions) -> Result<Deck> {
    o.validate()?;
    super::check_protocol(s.test, s.sigma3_mpa)?;
    if s.test.unload_reload.is_some() {
        crate::bail!(
            "test.unload_reload: the LIGGGHTS deck loads at one constant platen speed and has no \
             unload–reload cycles; run the cycles in rockdem or in the YADE deck"
        );
    }
    if s.material.bonded {
        bail!(
            "LIGGGHTS-PUBLIC has no bond model: the LIGGGHTS deck is for the unbonded specimen (material.bonded = false)"
        );
    }
    let t = s.test;
    let sp = s.specimen;
    let zeta = o.damping_ratio.unwrap_or(s.local_damping / PI);
    let cls = size_classes(&sp.spheres.radii, o.size_classes);
    let tabs = pair_tables(s, &cls, zeta);
    let ty = tabs.types;
    let nst = o.staves;
    let ntan = nst as f64 * (PI / nst as f64).tan();
    let nrec = (t.record_every_strain / (t.axial_strain_rate_per_s * s.dt_s))
        .ceil()
        .max(1.0) as u64;
    let (stl_files, mesh_refs, dirs) = meshes(0.5 * sp.diameter_m, sp.height_m, nst);
    let ctx = ScriptContext {
        header: comment_block(&header_common(s, DeckEngine::Liggghts), "# "),
        command: o.command.clone(),
        types: ty,
        zeta: num(zeta),
        local_damping: s.local_damping.to_string(),
        size_classes: cls
            .range
            .iter()
            .zip(&tabs.kn_wall)
            .map(|((lo, hi), kw)| {
                format!("{:.4}-{:.4} mm, wall kn {:.4e} N/m", lo * 1e3, hi * 1e3, kw)
            })
            .collect(),
        dt: num(s.dt_s),
        sigma3: num(s.sigma3_mpa * 1e6),
        rate: num(t.axial_strain_rate_per_s),
        maxstrain: num(t.max_axial_strain),
        drop: num(t.post_peak_drop),
        window: num(t.post_peak_window_strain),
        tol: num(t.consolidation_tolerance),
        alpha: num(t.servo_relaxation),
        vmax: num(t.servo_max_speed_m_s),
        nrec,
        skin: num(s.skin_m),
        tables: TableRows {
            kn: rows(ty, &tabs.kn),
            kt: rows(ty, &tabs.kt),
            gn: rows(ty, &tabs.gn),
            gt: rows(ty, &tabs.gt),
            mu: rows(ty, &tabs.mu),
        },
        mesh_ids: mesh_refs
            .iter()
            .map(|m| m.id.as_str())
            .collect::<Vec<_>>()
            .join(" "),
        meshes: mesh_refs,
        n_tan: num(ntan),
        two_n_tan: num(2.0 * ntan),
        stave_force_sum: dirs
            .iter()
            .enumerate()
            .map(|(k, (c, sn))| format!("f_m_s{k:02}[1]*{}+f_m_s{k:02}[2]*{}", num(*c), num(*sn)))
            .collect::<Vec<_>>()
            .join("+"),
        wall_stiffness_by_type: tabs
            .kn_wall
            .iter()
            .enumerate()
            .map(|(k, v)| format!("(type=={})*{}", k + 1, num(*v)))
            .collect::<Vec<_>>()
            .join("+"),
        staves: dirs
            .iter()
            .enumerate()
            .map(|(k, (c, sn))| Stave {
                k: format!("{k:02}"),
                c: num(*c),
                s: num(*sn),
            })
            .collect(),
        max_checks: t.consolidation_max_steps.div_ceil(100),
        consolidation_max_steps: t.consolidation_max_steps,
        curve_header: crate::lab::output::CURVE_HEADER,
    };
    let script = super::render("liggghts_triax.in", TEMPLATE, &ctx)?;

    let command = vec![
        o.command.clone(),
        "-echo".into(),
        "none".into(),
        "-in".into(),
        "triax.in".into(),
        "-log".into(),
        "log.liggghts".into(),
    ];
    let mut files = vec![
        DeckFile {
            name: "triax.in".into(),
            text: script,
            data: false,
        },
        DeckFile {
            name: "spheres.data".into(),
            text: data_file(s, &cls, ty),
            data: true,
        },
    ];
    files.extend(stl_files);
    let log = "liggghts.log".to_string();
    let meta = meta_file(
        s,
        DeckEngine::Liggghts,
        format!("{} > {log} 2>&1", command.join(" ")),
        &files,
        serde_json::json!({
            "options": o,
            "damping_ratio_used": zeta,
            "size_classes_used": cls.range.len(),
            "steps_per_record": nrec,
        }),
    );
    files.push(meta);
    Ok(Deck {
        engine: DeckEngine::Liggghts,
        main: "triax.in".into(),
        files,
        command,
        log,
    })
}
