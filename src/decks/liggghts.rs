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

fn matrix(name: &str, prop: &str, t: usize, v: &[f64]) -> String {
    let mut o = format!("fix {name} all property/global {prop} peratomtypepair {t}");
    for row in v.chunks(t) {
        o.push_str(" &\n   ");
        o.push_str(&row.iter().map(|x| num(*x)).collect::<Vec<_>>().join(" "));
    }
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

fn clamp_expr(v: &str, vmax: &str) -> String {
    format!("{v}-({v}>{vmax})*({v}-{vmax})-({v}<-{vmax})*({v}+{vmax})")
}

/// The LIGGGHTS deck for this setup (unbonded material).
pub fn deck(s: &DeckSetup<'_>, o: &LiggghtsOptions) -> Result<Deck> {
    o.validate()?;
    super::check_protocol(s.test, s.sigma3_mpa)?;
    if s.material.bonded {
        bail!(
            "LIGGGHTS-PUBLIC has no bond model: the LIGGGHTS deck is for the unbonded specimen (material.bonded = false)"
        );
    }
    let t = s.test;
    let sp = s.specimen;
    let rc = 0.5 * sp.diameter_m;
    let h = sp.height_m;
    let zeta = o.damping_ratio.unwrap_or(s.local_damping / PI);
    let cls = size_classes(&sp.spheres.radii, o.size_classes);
    let tabs = pair_tables(s, &cls, zeta);
    let ty = tabs.types;
    let nst = o.staves;
    let ntan = nst as f64 * (PI / nst as f64).tan();
    let nrec = (t.record_every_strain / (t.axial_strain_rate_per_s * s.dt_s))
        .ceil()
        .max(1.0) as u64;
    let max_checks = t.consolidation_max_steps.div_ceil(100);

    // ---- meshes
    let mut files = Vec::new();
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
    let mut mesh_files = vec![
        (
            "m_bot".to_string(),
            "mesh_bottom.stl".to_string(),
            [0.0, 0.0, 0.0],
        ),
        (
            "m_top".to_string(),
            "mesh_top.stl".to_string(),
            [0.0, 0.0, h],
        ),
    ];
    let mut stl_files = vec![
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
        stl_files.push(DeckFile {
            name: name.clone(),
            text: stl(&format!("stave_{k:02}"), &tris),
            data: false,
        });
        mesh_files.push((format!("m_s{k:02}"), name, [rc * c, rc * sn, 0.5 * h]));
    }

    // ---- header
    let mut header = header_common(s, DeckEngine::Liggghts);
    header.extend([
        String::new(),
        "Model: LIGGGHTS-PUBLIC 3.8.0, pair_style gran model hooke/stiffness tangential history (no rolling, no cohesion).".into(),
        format!(
            "  {} atom types: {} size classes of equal count (radius ranges below) + type {} for the walls. kn per class pair",
            ty,
            ty - 1,
            ty
        ),
        "  = mean of rockdem's pi r^2 E*/(R1+R2) over the specimen's near-contact pairs of that class pair (assign.rs);".into(),
        "  wall pairs: class mean of pi R E*; kt = kn/kappa*; friction mu (particles), wall mu (walls). Masses exact.".into(),
        format!(
            "  Contact viscous damping with critical ratio zeta = {} (rockdem: Cundall local damping alpha = {}; zeta = alpha/pi gives",
            num(zeta),
            s.local_damping
        ),
        "  the same energy loss per cycle of a linear oscillator): gamma = 2 zeta sqrt(m* k), class-mean masses; wall".into(),
        "  contacts undamped (as rockdem's; a viscous wall force ~ wall speed would enter the servo's measured stress).".into(),
        format!(
            "  Walls: 2 square platen meshes and {nst} planar staves (a polygon of apothem R), all moved with rockdem's servo law"
        ),
        "  (move/mesh linear/variable; one radial speed for every stave = rigid sleeve), stiffness sums of touching contacts".into(),
        "  from the per-atom wall forces (store_force). Loading: both platens at 0.5 x rate x H0, sleeve servo on.".into(),
        "What LIGGGHTS cannot check: bonds and bond breakage (LIGGGHTS-PUBLIC has no bond model), crack counts/types;".into(),
        "  Cundall local damping (absent: viscous contact damping instead, so dynamics differ); the unbalanced-force part of".into(),
        "  the consolidation criterion (stress criterion only); exact per-pair stiffness of a continuous size distribution".into(),
        "  (class means); the Coulomb limit uses |Fn| including the damping force; the sleeve is a polygon.".into(),
        "Size classes (type: radius range mm):".into(),
    ]);
    for (k, (lo, hi)) in cls.range.iter().enumerate() {
        header.push(format!(
            "  {}: {:.4}-{:.4} mm, wall kn {:.4e} N/m",
            k + 1,
            lo * 1e3,
            hi * 1e3,
            tabs.kn_wall[k]
        ));
    }

    // ---- script
    let mut sc = String::new();
    let w = &mut sc;
    let _ = writeln!(w, "{}", comment_block(&header, "# "));
    let _ = writeln!(w, "#");
    let _ = writeln!(
        w,
        "# Run (from this folder; do not use -screen none with mesh files: the Debian build crashes):"
    );
    let _ = writeln!(
        w,
        "#     {} -echo none -in triax.in -log log.liggghts > liggghts.log 2>&1",
        o.command
    );
    let _ = writeln!(
        w,
        "# Writes curve.csv (rockdem's columns; no cracks, no unbalanced force: nan) and status.txt (key=value)."
    );
    let _ = writeln!(w);
    let _ = writeln!(
        w,
        "# ---------------------------------------------------------------- parameters (written by rockdem)"
    );
    let params: Vec<(&str, String)> = vec![
        ("dt", num(s.dt_s)),
        ("sigma3", num(s.sigma3_mpa * 1e6)),
        ("rate", num(t.axial_strain_rate_per_s)),
        ("maxstrain", num(t.max_axial_strain)),
        ("drop", num(t.post_peak_drop)),
        ("window", num(t.post_peak_window_strain)),
        ("tol", num(t.consolidation_tolerance)),
        ("alpha", num(t.servo_relaxation)),
        ("vmax", num(t.servo_max_speed_m_s)),
    ];
    for (k, v) in &params {
        let _ = writeln!(w, "variable {k:<9} equal {v}");
    }
    let _ = writeln!(
        w,
        "variable nrec      equal {nrec}   # steps per curve point = record_every_strain / (rate dt)"
    );
    let _ = writeln!(w);
    let _ = writeln!(w, "atom_style      granular");
    let _ = writeln!(w, "atom_modify     map array");
    let _ = writeln!(w, "boundary        f f f");
    let _ = writeln!(w, "newton          off");
    let _ = writeln!(w, "communicate     single vel yes");
    let _ = writeln!(w, "units           si");
    let _ = writeln!(w, "read_data       spheres.data");
    let _ = writeln!(w, "neighbor        {} bin", num(s.skin_m));
    let _ = writeln!(w, "neigh_modify    delay 0");
    let _ = writeln!(w);
    let _ = writeln!(w, "{}", matrix("m_kn", "kn", ty, &tabs.kn));
    let _ = writeln!(w, "{}", matrix("m_kt", "kt", ty, &tabs.kt));
    let _ = writeln!(w, "{}", matrix("m_gn", "gamman_abs", ty, &tabs.gn));
    let _ = writeln!(w, "{}", matrix("m_gt", "gammat_abs", ty, &tabs.gt));
    let _ = writeln!(w, "{}", matrix("m_mu", "coefficientFriction", ty, &tabs.mu));
    let _ = writeln!(
        w,
        "pair_style      gran model hooke/stiffness tangential history absolute_damping on limitForce on"
    );
    let _ = writeln!(w, "pair_coeff      * *");
    let _ = writeln!(w, "timestep        ${{dt}}");
    let _ = writeln!(w);
    for (id, file, p) in &mesh_files {
        let _ = writeln!(
            w,
            "fix {id} all mesh/surface/stress file {file} type {ty} reference_point {} {} {}",
            num(p[0]),
            num(p[1]),
            num(p[2])
        );
    }
    let ids: Vec<&str> = mesh_files.iter().map(|m| m.0.as_str()).collect();
    let _ = writeln!(
        w,
        "fix walls all wall/gran model hooke/stiffness tangential history mesh n_meshes {} meshes {} store_force yes absolute_damping on limitForce on",
        ids.len(),
        ids.join(" ")
    );
    let _ = writeln!(w, "fix integr all nve/sphere");
    let _ = writeln!(w);
    let _ = writeln!(
        w,
        "# ---------------------------------------------------------------- measurement (compression positive)"
    );
    let _ = writeln!(w, "variable zb equal f_m_bot[9]");
    let _ = writeln!(w, "variable zt equal f_m_top[9]");
    let _ = writeln!(w, "variable hh equal v_zt-v_zb");
    let _ = writeln!(
        w,
        "variable rc equal f_m_s00[7]     # apothem of the stave polygon (stave 0 faces +x)"
    );
    let _ = writeln!(
        w,
        "variable ap equal {}*v_rc*v_rc  # polygon area",
        num(ntan)
    );
    let _ = writeln!(
        w,
        "variable al equal {}*v_rc*v_hh  # lateral area",
        num(2.0 * ntan)
    );
    let _ = writeln!(w, "variable fb equal -f_m_bot[3]");
    let _ = writeln!(w, "variable ft equal f_m_top[3]");
    let terms: Vec<String> = (0..nst)
        .map(|k| {
            let (c, sn) = dirs[k];
            format!("f_m_s{k:02}[1]*{}+f_m_s{k:02}[2]*{}", num(c), num(sn))
        })
        .collect();
    let _ = writeln!(w, "variable fs equal {}", terms.join("+"));
    let _ = writeln!(w, "variable sb equal v_fb/v_ap");
    let _ = writeln!(w, "variable st equal v_ft/v_ap");
    let _ = writeln!(w, "variable ss equal v_fs/v_al");
    let _ = writeln!(w);
    let _ = writeln!(
        w,
        "# ---------------------------------------------------------------- rockdem's servo (walls.rs)"
    );
    let _ = writeln!(
        w,
        "# inward speed = alpha A/(sum kn dt) (sigma3 - stress), |v| <= vmax; vmax when no contact."
    );
    let _ = writeln!(
        w,
        "# sum kn over touching contacts from the per-atom wall force (frictionless walls: bottom +z, top -z, sleeve radial)."
    );
    let kw: Vec<String> = tabs
        .kn_wall
        .iter()
        .enumerate()
        .map(|(k, v)| format!("(type=={})*{}", k + 1, num(*v)))
        .collect();
    let _ = writeln!(w, "variable kw  atom {}", kw.join("+"));
    let _ = writeln!(w, "variable kwb atom (f_force_walls[3]>0)*v_kw");
    let _ = writeln!(w, "variable kwt atom (f_force_walls[3]<0)*v_kw");
    let _ = writeln!(
        w,
        "variable kws atom ((f_force_walls[1]*x+f_force_walls[2]*y)<0)*v_kw"
    );
    let _ = writeln!(w, "compute kb all reduce sum v_kwb");
    let _ = writeln!(w, "compute kt all reduce sum v_kwt");
    let _ = writeln!(w, "compute ks all reduce sum v_kws");
    for (wname, area, stress) in [("b", "ap", "sb"), ("t", "ap", "st"), ("s", "al", "ss")] {
        let _ = writeln!(
            w,
            "variable u{wname} equal (c_k{wname}>0)*${{alpha}}*v_{area}/(c_k{wname}+(c_k{wname}<=0))/${{dt}}*(${{sigma3}}-v_{stress})+(c_k{wname}<=0)*${{vmax}}"
        );
    }
    let _ = writeln!(
        w,
        "fix srv all ave/time 1 1 1 v_ub v_ut v_us   # evaluated once per step, then capped"
    );
    for (k, wname) in ["b", "t", "s"].iter().enumerate() {
        let _ = writeln!(
            w,
            "variable c{wname} equal {}",
            clamp_expr(&format!("f_srv[{}]", k + 1), "${vmax}")
        );
    }
    let _ = writeln!(
        w,
        "variable vbz equal v_cb     # bottom platen velocity (consolidation: servo)"
    );
    let _ = writeln!(w, "variable vtz equal -v_ct    # top platen velocity");
    let _ = writeln!(
        w,
        "variable vr  equal -v_cs    # radial velocity of every stave (outward positive)"
    );
    let _ = writeln!(w, "fix vel all ave/time 1 1 1 v_vbz v_vtz v_vr");
    let _ = writeln!(w, "variable zero equal 0");
    let _ = writeln!(w, "variable mbz equal f_vel[1]");
    let _ = writeln!(w, "variable mtz equal f_vel[2]");
    let _ = writeln!(
        w,
        "fix mv_bot all move/mesh mesh m_bot linear/variable v_zero v_zero v_mbz"
    );
    let _ = writeln!(
        w,
        "fix mv_top all move/mesh mesh m_top linear/variable v_zero v_zero v_mtz"
    );
    for (k, (c, sn)) in dirs.iter().enumerate() {
        let _ = writeln!(w, "variable mx{k:02} equal f_vel[3]*{}", num(*c));
        let _ = writeln!(w, "variable my{k:02} equal f_vel[3]*{}", num(*sn));
        let _ = writeln!(
            w,
            "fix mv_s{k:02} all move/mesh mesh m_s{k:02} linear/variable v_mx{k:02} v_my{k:02} v_zero"
        );
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "variable stp equal step");
    let _ = writeln!(w, "thermo_style custom step atoms ke v_sb v_st v_ss");
    let _ = writeln!(w, "thermo_modify lost ignore norm no");
    let _ = writeln!(w, "thermo 2000");
    let _ = writeln!(w, "print \"state=consolidating\" file status.txt screen no");
    let _ = writeln!(w, "run 0");
    let _ = writeln!(w);
    let _ = writeln!(
        w,
        "# ---------------------------------------------------------------- consolidation: 5 consecutive checks every 100 steps"
    );
    let _ = writeln!(w, "variable conv equal 0");
    let _ = writeln!(w, "variable chk loop {max_checks}");
    let _ = writeln!(w, "label consol");
    let _ = writeln!(w, "run 100 pre no post no");
    let ok: Vec<String> = ["sb", "st", "ss"]
        .iter()
        .map(|v| format!("(abs(${{{v}}}-${{sigma3}})<=${{tol}}*${{sigma3}})"))
        .collect();
    let _ = writeln!(w, "variable ok equal {}", ok.join("&&"));
    let _ = writeln!(
        w,
        "if \"${{ok}} == 1\" then \"variable conv equal ${{conv}}+1\" else \"variable conv equal 0\""
    );
    let _ = writeln!(w, "if \"${{conv}} >= 5\" then \"jump SELF loading\"");
    let _ = writeln!(w, "next chk");
    let _ = writeln!(w, "jump SELF consol");
    let _ = writeln!(w, "print \"state=failed\" file status.txt screen no");
    let _ = writeln!(
        w,
        "print \"error=consolidation did not converge within {} steps (platens ${{sb}} / ${{st}} Pa, lateral ${{ss}} Pa)\" append status.txt screen no",
        t.consolidation_max_steps
    );
    let _ = writeln!(w, "jump SELF finished");
    let _ = writeln!(w);
    let _ = writeln!(
        w,
        "# ---------------------------------------------------------------- loading at constant strain rate"
    );
    let _ = writeln!(w, "label loading");
    let _ = writeln!(w, "variable s0 equal ${{stp}}");
    let _ = writeln!(w, "variable h0 equal ${{hh}}");
    let _ = writeln!(w, "variable r0 equal ${{rc}}");
    let _ = writeln!(w, "variable vl equal 0.5*${{rate}}*${{h0}}");
    let _ = writeln!(
        w,
        "# platens: constant velocity (new movers; redefining a variable used by a fix crashes runs with pre no)"
    );
    let _ = writeln!(w, "unfix mv_bot");
    let _ = writeln!(w, "unfix mv_top");
    let _ = writeln!(
        w,
        "fix mv_bot_l all move/mesh mesh m_bot linear 0 0 ${{vl}}"
    );
    let _ = writeln!(
        w,
        "fix mv_top_l all move/mesh mesh m_top linear 0 0 -${{vl}}"
    );
    let _ = writeln!(w, "variable ea equal (${{h0}}-v_hh)/${{h0}}");
    let _ = writeln!(w, "variable el equal -(v_rc-${{r0}})/${{r0}}");
    let _ = writeln!(w, "variable ev equal v_ea+2*v_el");
    let _ = writeln!(w, "variable s1 equal 0.5*(v_sb+v_st)/1e6");
    let _ = writeln!(w, "variable s3 equal v_ss/1e6");
    let _ = writeln!(w, "variable q  equal v_s1-v_s3");
    let _ = writeln!(w, "variable tt equal step*${{dt}}");
    let _ = writeln!(w, "print \"state=loading\" file status.txt screen no");
    let _ = writeln!(
        w,
        "print \"consolidation_steps=${{s0}}\" append status.txt screen no"
    );
    let _ = writeln!(
        w,
        "print \"load_start_step=${{s0}}\" append status.txt screen no"
    );
    let _ = writeln!(
        w,
        "print \"{}\" file curve.csv screen no",
        crate::lab::output::CURVE_HEADER
    );
    let line = "${stp},${tt},${ea},${el},${ev},${q},${s1},${s3},0,0,nan";
    let _ = writeln!(w, "print \"{line}\" append curve.csv screen no");
    let _ = writeln!(w, "variable qpk equal ${{q}}");
    let _ = writeln!(w, "variable bs equal -1");
    let _ = writeln!(
        w,
        "run 0            # set up the new movers (the loop below skips setup: pre no)"
    );
    let _ = writeln!(w, "label lp");
    let _ = writeln!(w, "run ${{nrec}} pre no post no");
    let _ = writeln!(w, "print \"{line}\" append curve.csv screen no");
    let _ = writeln!(w, "variable qn equal ${{q}}");
    let _ = writeln!(w, "variable en equal ${{ea}}");
    let _ = writeln!(
        w,
        "if \"${{qn}} > ${{qpk}}\" then \"variable qpk equal ${{qn}}\""
    );
    let _ = writeln!(
        w,
        "variable below equal (${{qpk}}>0)&&(${{qn}}<(1-${{drop}})*${{qpk}})"
    );
    let _ = writeln!(w, "if \"${{below}} == 0\" then \"variable bs equal -1\"");
    let _ = writeln!(
        w,
        "if \"${{below}} == 1 && ${{bs}} < 0\" then \"variable bs equal ${{en}}\""
    );
    let _ = writeln!(
        w,
        "variable win equal (${{bs}}>=0)&&((${{en}}-${{bs}})>=${{window}})"
    );
    let _ = writeln!(
        w,
        "if \"${{win}} == 1\" then \"print 'state=done' file status.txt screen no\" \"print 'stop_reason=post_peak_drop' append status.txt screen no\" \"jump SELF done\""
    );
    let _ = writeln!(
        w,
        "if \"${{en}} >= ${{maxstrain}}\" then \"print 'state=done' file status.txt screen no\" \"print 'stop_reason=strain_limit' append status.txt screen no\" \"jump SELF done\""
    );
    let _ = writeln!(w, "jump SELF lp");
    let _ = writeln!(w, "label done");
    let _ = writeln!(
        w,
        "print \"consolidation_steps=${{s0}}\" append status.txt screen no"
    );
    let _ = writeln!(
        w,
        "print \"load_start_step=${{s0}}\" append status.txt screen no"
    );
    let _ = writeln!(w, "print \"steps=${{stp}}\" append status.txt screen no");
    let _ = writeln!(
        w,
        "print \"peak_deviatoric_stress_mpa=${{qpk}}\" append status.txt screen no"
    );
    let _ = writeln!(w, "label finished");

    let command = vec![
        o.command.clone(),
        "-echo".into(),
        "none".into(),
        "-in".into(),
        "triax.in".into(),
        "-log".into(),
        "log.liggghts".into(),
    ];
    files.push(DeckFile {
        name: "triax.in".into(),
        text: sc,
        data: false,
    });
    files.push(DeckFile {
        name: "spheres.data".into(),
        text: data_file(s, &cls, ty),
        data: true,
    });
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
