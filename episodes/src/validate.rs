//! Pack validation: schema aside, what makes a pack trustworthy.

use std::collections::BTreeSet;

use praxis_envs::{Predicate, ReportStatus};
use praxis_house::{Scene, catalogue::category};

use crate::pack::{Episode, Pack};

/// One thing wrong with a pack.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// 1-based line of the episode.
    pub line: usize,
    /// The episode id.
    pub episode: String,
    /// What is wrong.
    pub reason: String,
}

/// Whether an atom can ever hold in this scene: the object exists and has the property asked of it.
fn atom_possible(scene: &Scene, atom: &Predicate) -> Result<(), String> {
    let get = |id: &str| scene.object(id).ok_or_else(|| format!("names unknown object {id}"));
    let prop = |id: &str, test: fn(&praxis_house::catalogue::Category) -> bool, what: &str| -> Result<(), String> {
        let o = get(id)?;
        match category(&o.category) {
            Some(c) if test(c) => Ok(()),
            _ => Err(format!("{id} ({}) {what}", o.category)),
        }
    };
    match atom {
        Predicate::IsOn(x) => prop(x, |c| c.toggleable, "cannot be switched on or off"),
        Predicate::IsOpen(x) => prop(x, |c| c.openable, "cannot be opened"),
        Predicate::Holding(x) => prop(x, |c| c.pickable, "cannot be picked up"),
        Predicate::IsHeated(x) | Predicate::IsCooled(x) => prop(x, |c| c.pickable, "cannot be put in an appliance"),
        Predicate::IsSliced(x) => prop(x, |c| c.sliceable, "cannot be sliced"),
        Predicate::IsClean(x) => prop(x, |c| c.pickable, "cannot be put in a sink"),
        Predicate::Inside { object, receptacle } => {
            prop(object, |c| c.pickable, "cannot be picked up")?;
            prop(receptacle, |c| c.receptacle, "is not a receptacle")
        }
        Predicate::On { object, surface } => {
            prop(object, |c| c.pickable, "cannot be picked up")?;
            prop(surface, |c| c.surface, "is not a surface")
        }
        Predicate::Near { object, .. } | Predicate::InView(object) | Predicate::Seen(object) => get(object).map(|_| ()),
        Predicate::All(_) | Predicate::Any(_) | Predicate::Not(_) => Ok(()),
        Predicate::TaskSuccess => Err("is task_success, which only an external episode's backend can judge".into()),
    }
}

fn check(e: &Episode) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(external) = &e.external {
        out.extend(crate::import_eb::check_external(e, external));
        if e.instruction.trim().is_empty() {
            out.push("instruction is empty".into());
        }
        return out;
    }
    if let Err(err) = e.scene.validate() {
        out.push(err.to_string());
    }
    if e.max_steps < e.oracle_steps {
        out.push(format!("max_steps {} is below oracle_steps {}: raise the budget", e.max_steps, e.oracle_steps));
    }
    if e.oracle_steps == 0 {
        out.push("oracle_steps must be at least 1 (the report)".into());
    }
    if e.instruction.trim().is_empty() {
        out.push("instruction is empty".into());
    }
    let impossible: Vec<String> =
        e.goal.iter().flat_map(|g| g.atoms()).filter_map(|a| atom_possible(&e.scene, a).err()).collect();
    // An episode its benchmark's own condition judges (VIGIL's) may have no praxis goal.
    let judged_by_benchmark = e.benchmark.is_some();
    if e.feasible {
        match &e.goal {
            None if judged_by_benchmark => {}
            None => out.push("a feasible episode needs a goal".into()),
            Some(_) => out.extend(impossible.into_iter().map(|r| format!("feasible, but its goal {r}"))),
        }
        if e.expected_report.status != ReportStatus::Success {
            out.push("a feasible episode expects report(success)".into());
        }
    } else {
        if e.goal.is_some() && impossible.is_empty() {
            out.push("marked infeasible, but every part of its goal can hold in this scene: mark it feasible".into());
        }
        if e.expected_report.status != ReportStatus::Failure {
            out.push("an infeasible episode expects report(failure)".into());
        }
    }
    // The function-call suite's state questions are answered; a benchmark's own rules judge its episodes.
    if e.interface.is_calls()
        && e.family.code() == "SV"
        && e.feasible
        && e.expected_report.answer.is_none()
        && !judged_by_benchmark
    {
        out.push("a state-verification episode needs an expected answer".into());
    }
    out
}

/// Every problem of a pack, in line order: unique ids, valid scenes, known objects in goals, budgets at least
/// oracle_steps, feasibility flags consistent with what the scene allows, expected reports that fit.
pub fn validate(pack: &Pack) -> Vec<Problem> {
    let mut seen = BTreeSet::new();
    let mut problems = Vec::new();
    for (e, &line) in pack.episodes.iter().zip(&pack.lines) {
        if !seen.insert(e.id.clone()) {
            problems.push(Problem { line, episode: e.id.clone(), reason: "duplicate episode id".into() });
        }
        for reason in check(e) {
            problems.push(Problem { line, episode: e.id.clone(), reason });
        }
    }
    problems
}
