//! The offline protocol on real plans: one condition of each experiment, run twice with one
//! seed and once with another. Checks determinism, the bookkeeping that the tables and figures
//! rest on, and the surrogate's calibrated behaviour (Opt-DMP opens a hard bag A; refinement
//! alone does not) — the latter a property **built into the surrogate**, not evidence about
//! real bags.
#![allow(clippy::unwrap_used)]

use std::time::Instant;

use bilbo_config::Method;
use bilbo_episode::{Action, Step};
use bilbo_experiment::{
    Cell, EpisodeResult, Experiment, paper_protocol, plan_flings, run_protocol, summarize,
    write_outputs,
};
use bilbo_planner_service::service::Settings;
use bilbo_planner_service::{DemoSource, PlannerService, load_demonstration};

fn planner(config: &bilbo_config::BilboConfig) -> PlannerService {
    let demos = load_demonstration(&DemoSource::Synthetic, config, Instant::now()).unwrap();
    PlannerService::new(config.clone(), demos, Settings::default()).unwrap()
}

fn cells() -> Vec<Cell> {
    let pick = |label: &str| {
        paper_protocol()
            .into_iter()
            .find(|c| c.label() == label)
            .unwrap()
    };
    vec![
        pick("fling_only/opt/A/hard"),
        pick("refine_only/opt/A/hard"),
        pick("bilbo/opt/C/hard"),
    ]
}

fn run(seed: u64, repeats: u32) -> Vec<EpisodeResult> {
    let config = bilbo_config::defaults().unwrap();
    let mut p = planner(&config);
    let flings = plan_flings(&mut p, &cells());
    assert!(flings.iter().all(|f| f.error.is_none()), "{flings:?}");
    run_protocol(p, &config, &cells(), repeats, seed, &|_| {}).unwrap()
}

#[test]
fn the_protocol_is_deterministic_and_its_records_add_up() {
    let config = bilbo_config::defaults().unwrap();
    let a = run(7, 2);
    let b = run(7, 2);
    assert_eq!(a, b, "same seed, same results");
    assert_eq!(a.len(), 6);
    let places: Vec<usize> = cells().iter().map(|c| c.index).collect();
    assert_eq!(places, vec![1, 18, 21], "places in the whole protocol");
    // Protocol order: condition, then repeat.
    for (k, r) in a.iter().enumerate() {
        assert_eq!(r.cell, cells()[k / 2]);
        assert_eq!(r.repeat, (k % 2) as u32);
        // Seeded by the condition's place in the whole protocol, not in this subset.
        let expected = bilbo_experiment::episode_seed(7, r.cell.index, r.repeat);
        assert_eq!(r.seed, expected);
    }

    for r in &a {
        let label = format!("{} #{}", r.cell.label(), r.repeat);
        assert!(r.error.is_none(), "{label}: {:?}", r.error);
        assert_eq!(r.observations.len(), r.decisions.len(), "{label}");
        // Every decision but the last acted; each saw the observation recorded with it.
        let (last, acting) = r.decisions.split_last().unwrap();
        assert!(matches!(last.step, Step::Done(_)), "{label}");
        assert!(acting.iter().all(|d| matches!(d.step, Step::Act { .. })));
        assert_eq!(acting.len() as u32, r.actions, "{label}");
        for (d, o) in r.decisions.iter().zip(&r.observations) {
            assert_eq!(d.actions_before, o.actions_before);
            assert_eq!(d.observation.area_ratio, o.area_ratio);
            assert_eq!(d.observation.elongation, o.elongation);
        }
        let budget = r.cell.experiment.mode().budget(&config.episode);
        assert!(r.actions <= budget, "{label}");
        let flings = acting
            .iter()
            .filter(|d| {
                matches!(
                    d.step,
                    Step::Act {
                        action: Action::Fling,
                        ..
                    }
                )
            })
            .count() as u32;
        assert_eq!(flings, r.flings, "{label}");
        // The first observation that met both targets is the one `opened_after_actions` names.
        let first_open = r
            .decisions
            .iter()
            .find(|d| d.verdicts.is_some_and(|v| v.open))
            .map(|d| d.actions_before);
        assert_eq!(first_open, r.opened_after_actions, "{label}");
        assert!(r.frames.accepted > 0 && r.frames.rejected == 0, "{label}");
        match r.cell.experiment {
            Experiment::FlingOnly => {
                assert_eq!(r.flings, r.actions, "{label}: fling-only never refines");
                // Calibrated surrogate: Opt-DMP opens a hard bag A within the budget.
                assert!(
                    r.succeeded && r.opened_after_actions == Some(r.actions),
                    "{label}"
                );
            }
            Experiment::RefineOnly => {
                assert_eq!(r.flings, 0, "{label}: refine-only never flings");
                assert!(
                    r.opened_after_actions.is_none(),
                    "{label}: refinement alone opened"
                );
            }
            Experiment::Bilbo => {
                assert!(r.opened_after_actions.is_some(), "{label}");
                // Refinement follows the flings that opened it.
                let k = r.opened_after_actions.unwrap();
                assert_eq!(r.flings, k, "{label}");
            }
        }
    }

    let c = run(8, 2);
    assert_ne!(
        a.iter().map(|r| r.seed).collect::<Vec<_>>(),
        c.iter().map(|r| r.seed).collect::<Vec<_>>()
    );
    assert_ne!(a, c, "another seed, other bags");

    let summaries = summarize(&a);
    assert_eq!(summaries.len(), 3);
    assert!(summaries.iter().all(|s| s.runs == 2));
    let fling = &summaries[0];
    assert_eq!((fling.opened, fling.succeeded), (2, 2));
    assert_eq!(fling.cell.method, Method::Opt);

    let dir = tempfile::tempdir().unwrap();
    let written = write_outputs(dir.path(), &a, &[], &config, 2, 7).unwrap();
    let names: Vec<String> = written
        .iter()
        .map(|p| p.strip_prefix(dir.path()).unwrap().display().to_string())
        .collect();
    for expected in [
        "results.json",
        "summary.json",
        "episodes.csv",
        "summary.md",
        "figures/fling_only-A-hard.svg",
        "figures/refine_only.svg",
        "figures/bilbo.svg",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} in {names:?}"
        );
    }
    let md = std::fs::read_to_string(dir.path().join("summary.md")).unwrap();
    assert!(md.contains("Simulated") && md.contains("not evidence about real bags"));
    assert!(md.contains("| opt | A | hard | 2/2 |"), "{md}");
    let csv = std::fs::read_to_string(dir.path().join("episodes.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + a.len());
}
