//! `rockdem fit` on tiny specimens: recovery of known parameters from data the engine made,
//! bounds and budget, resume from the cache, and refusal of bad plans before any simulation.

use rockdem::fit::plan::objective::{Objective, packings};
use rockdem::fit::plan::run_fit;
use rockdem::fit::plan::schema::Plan;
use std::path::{Path, PathBuf};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// A plan on a ~180-particle GPM at a fast rate: small enough for a test, still bonded rock.
fn tiny_plan(params: &str, targets: &str, search: &str) -> String {
    tiny_plan_on("[1, 2, 3]", params, targets, search)
}

fn tiny_plan_on(seeds: &str, params: &str, targets: &str, search: &str) -> String {
    format!(
        r#"
name = "tiny"
scale = 0.3
seeds = {seeds}
[models]
gpm = "{}"
[loading]
axial_strain_rate_per_s = 10.0
max_axial_strain = 0.02
post_peak_drop = 0.1
[search]
{search}
{params}
{targets}
"#,
        repo("configs/gpm-text-implied.toml").display()
    )
}

const FOUR: &str = r#"
[[parameter]]
name = "material.modulus_gpa"
lower = 0.5
upper = 4.0
start = 1.0
[[parameter]]
name = "material.stiffness_ratio"
lower = 0.2
upper = 2.0
start = 0.5
[[parameter]]
name = "material.bond_cohesion_mpa"
lower = 5.0
upper = 40.0
start = 10.0
[[parameter]]
name = "material.bond_tensile_strength_mpa"
lower = 5.0
upper = 40.0
start = 10.0
"#;

fn targets_from(values: &[(&str, &str, f64, f64)]) -> String {
    values
        .iter()
        .map(|(id, q, s3, v)| {
            format!(
                "[[target]]\nid = \"{id}\"\nquantity = \"{q}\"\nconfining_mpa = [{s3:?}]\nvalue = {v:?}\n"
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn parse(text: &str) -> rockdem::Result<rockdem::fit::plan::schema::Resolved> {
    Plan::parse(text, "<test>", Path::new("/"))
}

fn err(text: &str) -> String {
    format!("{:#}", parse(text).expect_err("the plan must be refused"))
}

const ONE_TARGET: &str = r#"
[[target]]
id = "q"
quantity = "peak_deviatoric_stress_mpa"
confining_mpa = [3.0]
value = 10.0
"#;

const ONE_PARAM: &str = r#"
[[parameter]]
name = "material.bond_cohesion_mpa"
lower = 5.0
upper = 40.0
"#;

#[test]
fn bad_plans_are_refused_before_any_simulation_naming_the_field() {
    let search = "evaluations = 20";
    // Unknown parameter: named, with the valid names listed.
    let e = err(&tiny_plan(
        "[[parameter]]\nname = \"material.cohesion\"\nlower = 1\nupper = 2\n",
        ONE_TARGET,
        search,
    ));
    assert!(e.contains("unknown parameter `material.cohesion`"), "{e}");
    assert!(e.contains("material.bond_cohesion_mpa"), "{e}");
    // Bound outside the physical range: the field, the value and the range.
    let e = err(&tiny_plan(
        "[[parameter]]\nname = \"material.friction\"\nlower = 0.1\nupper = 20\n",
        ONE_TARGET,
        search,
    ));
    assert!(e.contains("upper bound 20"), "{e}");
    assert!(e.contains("material.friction"), "{e}");
    assert!(e.contains("[0, 10]") || e.contains("10"), "{e}");
    // Empty parameter list.
    let e = err(&tiny_plan("", ONE_TARGET, search));
    assert!(e.contains("no [[parameter]]"), "{e}");
    // Zero budget.
    let e = err(&tiny_plan(ONE_PARAM, ONE_TARGET, "evaluations = 0"));
    assert!(e.contains("search.evaluations = 0"), "{e}");
    // A budget too small for one generation.
    let e = err(&tiny_plan(ONE_PARAM, ONE_TARGET, "evaluations = 3"));
    assert!(e.contains("too small"), "{e}");
    // No usable value: a reference entry without a number, none at all, a sweep without its end.
    for (t, want) in [
        (
            "[[target]]\nid = \"x\"\nquantity = \"axial_strain_at_peak\"\nconfining_mpa = [3.0]\nreference = \"sweep.emod.peak_strain\"\n",
            "no value",
        ),
        (
            "[[target]]\nid = \"x\"\nquantity = \"peak_deviatoric_stress_mpa\"\nconfining_mpa = [3.0]\n",
            "no value",
        ),
        (
            "[[target]]\nid = \"x\"\nquantity = \"peak_deviatoric_stress_mpa\"\nconfining_mpa = [3.0]\nreference = \"sweep.coh.peak.gpm\"\n",
            "end = \"from\" or \"to\"",
        ),
        (
            "[[target]]\nid = \"x\"\nquantity = \"peak_deviatoric_stress_mpa\"\nconfining_mpa = [3.0]\nreference = \"no.such.entry\"\n",
            "not an entry",
        ),
        (
            "[[target]]\nid = \"x\"\nquantity = \"cohesion_mpa\"\nconfining_mpa = [3.0]\nvalue = 2.0\n",
            "two or more",
        ),
    ] {
        let e = err(&tiny_plan(ONE_PARAM, t, search));
        assert!(e.contains(want), "want `{want}` in: {e}");
    }
    let e = err(&tiny_plan(ONE_PARAM, "", search));
    assert!(e.contains("no [[target]]"), "{e}");
    // Unknown keys are named.
    let e = err(&tiny_plan(
        ONE_PARAM,
        ONE_TARGET,
        "evaluations = 20\nbudget = 3",
    ));
    assert!(e.contains("budget"), "{e}");
    // An `at` override outside its range names it.
    let e = err(&tiny_plan(
        ONE_PARAM,
        "[[target]]\nid = \"x\"\nquantity = \"peak_deviatoric_stress_mpa\"\nconfining_mpa = [3.0]\nvalue = 5.0\nat = { \"material.friction\" = -1.0 }\n",
        search,
    ));
    assert!(e.contains("material.friction"), "{e}");
}

/// The true model's target values on the plan's first packing.
fn truth(plan_text: &str, truth: &[f64], dir: &Path) -> Vec<f64> {
    let plan = parse(plan_text).unwrap();
    let packs = packings(&plan, &dir.join("specimens"), true).unwrap();
    let obj = Objective::new(&plan, packs, dir.join("cache"));
    let e = obj.evaluate(truth, &plan.plan.seeds[..1]).unwrap();
    e.targets.iter().map(|t| t.mean.unwrap()).collect()
}

#[test]
fn four_known_parameters_are_recovered_from_data_the_engine_made() {
    let dir = tempfile::tempdir().unwrap();
    let ids = [
        ("E2", "youngs_modulus_gpa", 2.0),
        ("nu2", "poisson_ratio", 2.0),
        ("q2", "peak_deviatoric_stress_mpa", 2.0),
        ("E8", "youngs_modulus_gpa", 8.0),
        ("nu8", "poisson_ratio", 8.0),
        ("q8", "peak_deviatoric_stress_mpa", 8.0),
        ("q0", "peak_deviatoric_stress_mpa", 0.0),
        ("tc0", "tensile_crack_percent", 0.0),
        ("tc2", "tensile_crack_percent", 2.0),
    ];
    let placeholder: Vec<_> = ids.iter().map(|&(i, q, s)| (i, q, s, 1.0)).collect();
    let search =
        "evaluations = 97\npopulation = 8\ninitial_step = 0.3\nsearch_packings = 1\nfinalists = 1";
    let truth_x = [1.8, 1.0, 18.0, 12.0];
    // One packing: the data are what the engine gives on it, so the truth has zero misfit.
    let values = truth(
        &tiny_plan_on("[1]", FOUR, &targets_from(&placeholder), search),
        &truth_x,
        dir.path(),
    );
    let data: Vec<_> = ids
        .iter()
        .zip(&values)
        .map(|(&(i, q, s), &v)| (i, q, s, v))
        .collect();
    let text = tiny_plan_on("[1]", FOUR, &targets_from(&data), search);
    let plan = parse(&text).unwrap();
    let out = dir.path().join("fit");
    let r = run_fit(&plan, &out, 0, None, true).unwrap();
    // Budget and bounds.
    assert!(
        r.search.steps.len() <= 97,
        "{} evaluations",
        r.search.steps.len()
    );
    for s in &r.search.steps {
        for (p, v) in plan.plan.parameters.iter().zip(&s.evaluation.values) {
            assert!(
                *v >= p.lower && *v <= p.upper,
                "{} = {v} left its bounds",
                p.name
            );
        }
    }
    let best = &r.search.finalists[0];
    let start = r.search.start();
    eprintln!(
        "recovered {:?} (truth {truth_x:?}), misfit {} -> {} in {} evaluations",
        best.values,
        start.misfit,
        best.misfit,
        r.search.steps.len()
    );
    assert!(
        best.misfit < 0.35 * start.misfit,
        "misfit {} -> {}",
        start.misfit,
        best.misfit
    );
    // Recovered within 25 %: a bonded specimen of 180 particles is chaotic (twins differing by
    // 0.1 % in E* differ by several % in peak and more in E50, tests/diagnosis.rs), so the misfit
    // has a floor of about 0.1 around the truth and 97 evaluations do not pin the truth exactly.
    for ((p, &v), &t) in plan.plan.parameters.iter().zip(&best.values).zip(&truth_x) {
        assert!(
            ((v - t) / t).abs() < 0.25,
            "{}: recovered {v}, truth {t} (all: {:?})",
            p.name,
            best.values
        );
    }
}

#[test]
fn a_repeated_fit_reads_every_run_from_the_cache_and_gives_identical_results() {
    let dir = tempfile::tempdir().unwrap();
    let text = tiny_plan(
        ONE_PARAM,
        ONE_TARGET,
        "evaluations = 9\npopulation = 4\nsearch_packings = 1\nfinalists = 2",
    );
    let plan = parse(&text).unwrap();
    let out = dir.path().join("fit");
    let a = run_fit(&plan, &out, 2, None, true).unwrap();
    assert!(a.runs > 0);
    let b = run_fit(&plan, &out, 1, None, true).unwrap();
    assert_eq!(b.runs, 0, "the second fit ran simulations");
    let same = |r: &rockdem::fit::plan::FitResult| {
        serde_json::to_string(&(&r.search.steps, &r.search.finalists, &r.search.start)).unwrap()
    };
    assert_eq!(same(&a), same(&b));
}
