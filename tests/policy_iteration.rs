//! Policy iteration on the joint almost-sure LP (mathematics section 12) against the simplex:
//! the same optimum to 1e-9 on random instances at every interval, the same infeasible verdicts,
//! and a fallback to the simplex where a policy's chain splits into several closed classes.

mod support;

use std::time::Duration;

use sdmc_codesign::control::Limit;
use sdmc_codesign::solve::{
    DefaultEngine, Fallback, LinearProgram, LpEngine, LpOutcome, Model, OccupationProgram,
    PolicyIteration, almost_sure_lp, one_norm_lp,
};
use serde_json::{Value, json};
use support::SplitMix;
use support::instances::{parse, random_instance};

fn limit() -> Limit {
    Limit::after(Duration::from_secs(60))
}

/// Both engines' answers agree: optimal at the same cost (to 1e-9 relative), or both infeasible.
fn same_answer(lp: &LinearProgram, pi: &LpOutcome, reference: &LpOutcome, what: &str) {
    match (pi, reference) {
        (
            LpOutcome::Optimal { x, objective },
            LpOutcome::Optimal {
                objective: best, ..
            },
        ) => {
            assert!(
                (objective - best).abs() <= 1e-9 * best.abs().max(1.0),
                "{what}: {objective} against {best}"
            );
            assert!(
                lp.max_violation(x) <= 1e-9,
                "{what}: {}",
                lp.max_violation(x)
            );
            assert!((lp.objective(x) - objective).abs() <= 1e-15 * objective.abs().max(1.0));
        }
        (LpOutcome::Infeasible, LpOutcome::Infeasible) => {}
        other => panic!("{what}: {other:?}"),
    }
}

/// How many of the engine's answers were optimal and how many infeasible, each checked against
/// the simplex's.
#[derive(Default)]
struct Tally {
    optimal: usize,
    infeasible: usize,
}

impl Tally {
    fn check(&mut self, engine: &dyn LpEngine, lp: &LinearProgram, what: &str) {
        let reference = DefaultEngine::default().solve(lp, &limit());
        let answer = engine.solve(lp, &limit());
        match &answer {
            LpOutcome::Optimal { .. } => self.optimal += 1,
            LpOutcome::Infeasible => self.infeasible += 1,
            _ => {}
        }
        same_answer(lp, &answer, &reference, what);
    }
}

/// The LP without its side row, maximising the contraction: a plain average-cost MDP.
fn widest(program: &OccupationProgram) -> LinearProgram {
    let mut lp = almost_sure_lp(program, 1.0, 0.0);
    let row = lp.rows.pop().expect("the side row");
    lp.cost = vec![0.0; lp.n_vars()];
    for (j, a) in row.terms {
        lp.cost[j] = -a;
    }
    lp
}

#[test]
fn policy_iteration_finds_the_simplex_optimum_at_every_interval() {
    let mut rng = SplitMix(23);
    let mut tally = Tally::default();
    for trial in 0..24 {
        let dims = [(2, 3, 2, 2), (3, 4, 3, 2), (4, 5, 2, 3), (2, 8, 4, 2)][trial % 4];
        let (json, _) = random_instance(&mut rng, dims.0, dims.1, dims.2, dims.3);
        let spec = parse(&json);
        let program = OccupationProgram::new(&spec, Model::Joint);
        let engine = PolicyIteration::new(&spec);
        let plain = widest(&program);
        let most = match DefaultEngine::default().solve(&plain, &limit()) {
            LpOutcome::Optimal { objective, .. } => -objective,
            other => panic!("{other:?}"),
        };
        same_answer(
            &plain,
            &engine.solve(&plain, &limit()),
            &DefaultEngine::default().solve(&plain, &limit()),
            &format!("trial {trial}, widest"),
        );
        // From an interval nothing constrains to one past the largest certified.
        for fraction in [-0.5, 0.0, 0.3, 0.7, 0.95, 1.0, 1.2] {
            let interval = fraction * most.abs();
            let lp = almost_sure_lp(&program, 1.0, interval);
            tally.check(&engine, &lp, &format!("trial {trial} at {fraction}"));
        }
    }
    // Every kind of answer was met, not only the easy one.
    let Tally {
        optimal,
        infeasible,
    } = tally;
    assert!(optimal >= 100 && infeasible >= 20, "{optimal} {infeasible}");
}

/// Each state's first action keeps the environment where it is: policies that stay everywhere
/// split the chain into one closed class per state, which policy iteration cannot evaluate.
fn with_parking(mut json: Value) -> Value {
    let states: Vec<String> =
        serde_json::from_value(json["environment"]["states"].clone()).unwrap();
    let action = json["environment"]["actions"][0].clone();
    let action = action.as_str().unwrap().to_owned();
    for s in &states {
        json["environment"]["transitions"][s][&action] = json!({ s.clone(): 1.0 });
        json["environment"]["cost"][s][&action] = json!(0.0);
    }
    json
}

#[test]
fn several_closed_classes_fall_back_to_the_simplex_with_the_same_answer() {
    let mut rng = SplitMix(5);
    let mut declined = 0;
    for trial in 0..12 {
        let (json, _) = random_instance(&mut rng, 2, 4, 3, 2);
        let spec = parse(&with_parking(json));
        let program = OccupationProgram::new(&spec, Model::Joint);
        let structured = PolicyIteration::new(&spec);
        let both = Fallback(PolicyIteration::new(&spec), DefaultEngine::default());
        for interval in [0.0, 0.2, 0.5] {
            let lp = almost_sure_lp(&program, 1.0, interval);
            let reference = DefaultEngine::default().solve(&lp, &limit());
            let answer = structured.solve(&lp, &limit());
            if let LpOutcome::Failed(_) = answer {
                declined += 1;
            } else {
                same_answer(&lp, &answer, &reference, &format!("trial {trial}"));
            }
            same_answer(
                &lp,
                &both.solve(&lp, &limit()),
                &reference,
                &format!("trial {trial}"),
            );
        }
    }
    assert!(
        declined > 0,
        "no instance reached a policy with several closed classes"
    );
}

#[test]
fn lps_of_other_shapes_are_declined() {
    let mut rng = SplitMix(9);
    let (json, _) = random_instance(&mut rng, 2, 3, 2, 2);
    let spec = parse(&json);
    let program = OccupationProgram::new(&spec, Model::Joint);
    let engine = PolicyIteration::new(&spec);
    let mut two_rows = almost_sure_lp(&program, 1.0, 0.01);
    two_rows.rows.push(two_rows.rows[0].clone());
    assert!(matches!(
        engine.solve(&two_rows, &limit()),
        LpOutcome::Failed(_)
    ));
    let paper = OccupationProgram::new(&spec, Model::Paper);
    let lp = almost_sure_lp(&paper, 1.0, 0.01);
    assert!(matches!(engine.solve(&lp, &limit()), LpOutcome::Failed(_)));
}

/// The one-norm program of `lp` has a side row per rate: column generation over policies.
#[test]
fn column_generation_finds_the_simplex_optimum_of_the_one_norm_program() {
    let mut rng = SplitMix(31);
    let mut tally = Tally::default();
    for trial in 0..16 {
        let dims = [(2, 3, 2, 2), (3, 4, 3, 2), (4, 5, 2, 3), (3, 8, 4, 2)][trial % 4];
        let (json, _) = random_instance(&mut rng, dims.0, dims.1, dims.2, dims.3);
        let spec = parse(&json);
        let program = OccupationProgram::new(&spec, Model::Joint);
        let engine = PolicyIteration::new(&spec);
        for lambda_bar in [0.5, 1.0, 1.5, 2.0, 3.0, 5.0] {
            let lp = one_norm_lp(&program, lambda_bar);
            tally.check(&engine, &lp, &format!("trial {trial} at {lambda_bar}"));
        }
    }
    let Tally {
        optimal,
        infeasible,
    } = tally;
    assert!(optimal >= 40 && infeasible >= 10, "{optimal} {infeasible}");
}
