//! The episode engine's two adapters decide alike: the daemon's [`EpisodeRunner`] (iceoryx2
//! clients, a polling supervisor cycle, the arms' hand-off) and the experiment's
//! [`run_episode`] (direct calls, a clock that jumps to the engine's next wake-up), each run
//! on the same simulated bags — the same seeds, the same surrogate, the same planner — take
//! the same decisions (action, step, budget used) and end the same way. The daemon's side is
//! read back from its own episode recording, as a lab would analyse it.
//!
//! The daemon's side runs here in one process on a simulated clock, with the production
//! runner and real iceoryx2 services: this test answers the plan and settled requests the
//! runner sends (as `bilbo-planner` and `bilbo-perception` would, from the same
//! [`OfflineStack`] the experiment uses), and plays the daemon's part for an accepted motion
//! (both arms stream it at 1 kHz after the start delay, then hold). The runner is stepped
//! every simulated millisecond, and again within the same millisecond while the peers answer,
//! so both adapters see the simulated world at the same times: their decisions must agree
//! exactly, metrics included. (With answers one cycle late the surrogate bag, whose response
//! to a fling depends on when it happens, drifts apart within a few actions.)
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::VecDeque;
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::Ordering;
use std::time::Instant;

use bilbo_config::BilboConfig;
use bilbo_control::episode_runner::{
    EpisodeIo, EpisodeRunner, RunnerRequest, StartChecks, recorded_action,
};
use bilbo_control::events::EventSink;
use bilbo_control::handoff::Shared;
use bilbo_control_core::CommandedState;
use bilbo_episode::Stage;
use bilbo_experiment::offline_stack::OfflineStack;
use bilbo_experiment::{Cell, Experiment, episode_seed, paper_protocol, plan_flings, run_episode};
use bilbo_planner_service::codes::method_code;
use bilbo_planner_service::service::Settings;
use bilbo_planner_service::{DemoSource, PlannerService, check_request, load_demonstration};
use bilbo_recording::{OutcomeResult, read_recording};
use bilbo_shm_types::domain::{domain_config, unique_test_prefix};
use bilbo_shm_types::{
    EpisodeCommand, EpisodeMode, EpisodeStage, InitialState, Joints, LoopMode, Name, PlanReply,
    PlanStatus, ServiceNames, open, qos,
};
use iceoryx2::prelude::{NodeBuilder, ipc};

/// The arms rest this long before an episode (the experiment's rest before its episodes).
const REST_BEFORE_S: f64 = 1.0;
/// Longer than any episode of the protocol takes in simulated time.
const MAX_EPISODE_MS: u64 = 600_000;

fn wire_mode(e: Experiment) -> EpisodeMode {
    match e {
        Experiment::FlingOnly => EpisodeMode::DynamicOnly,
        Experiment::RefineOnly => EpisodeMode::RefinementOnly,
        Experiment::Bilbo => EpisodeMode::Bilbo,
    }
}

/// One decision as both adapters report it.
#[derive(Debug, Clone, PartialEq)]
struct Row {
    actions_before: u32,
    stage: String,
    action: &'static str,
    delta_m: Option<f64>,
    area_ratio: Option<f64>,
    volume_ratio: Option<f64>,
    elongation: Option<f64>,
    gripper_distance_m: f64,
}

/// What one adapter decided, and how its episode ended (result, reason, actions).
#[derive(Debug, PartialEq)]
struct Decided {
    rows: Vec<Row>,
    ending: (String, String, u32),
}

fn experiment_side(
    planner: &Mutex<PlannerService>,
    config: &BilboConfig,
    cell: &Cell,
    seed: u64,
) -> Decided {
    let r = run_episode(planner, config, cell, 0, seed).unwrap();
    let rows = r
        .decisions
        .iter()
        .map(|d| {
            let (action, delta_m) = recorded_action(&d.step);
            Row {
                actions_before: d.actions_before,
                stage: match d.stage {
                    Stage::Dynamic => EpisodeStage::Dynamic,
                    Stage::Refinement => EpisodeStage::Refinement,
                }
                .name()
                .to_owned(),
                action,
                delta_m,
                area_ratio: d.observation.area_ratio,
                volume_ratio: d.observation.volume_ratio,
                elongation: d.observation.elongation,
                gripper_distance_m: d.observation.gripper_distance_m,
            }
        })
        .collect();
    let (result, reason) = match r.error {
        Some(e) => ("aborted".to_owned(), e),
        None => (
            if r.succeeded { "succeeded" } else { "failed" }.to_owned(),
            r.outcome,
        ),
    };
    Decided {
        rows,
        ending: (result, reason, r.actions),
    }
}

/// The daemon's side, from the episode's recording in `dir`.
fn recorded(dir: &Path) -> Decided {
    let files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(files.len(), 1, "one recording: {files:?}");
    let rec = read_recording(&files[0]).unwrap();
    assert!(rec.complete, "the recording was finished");
    let rows = rec
        .decisions()
        .map(|d| Row {
            actions_before: d.actions_done,
            stage: d.stage.clone(),
            action: match d.action.as_str() {
                "fling" => "fling",
                "reverse" => "reverse",
                "refine" => "refine",
                "stop" => "stop",
                other => panic!("unknown recorded action {other:?}"),
            },
            delta_m: d.delta_m,
            area_ratio: d.observation.area_ratio,
            volume_ratio: d.observation.volume_ratio,
            elongation: d.observation.elongation,
            gripper_distance_m: d.observation.gripper_distance_m.unwrap(),
        })
        .collect();
    let outcome = rec.outcome().unwrap();
    let result = match outcome.result {
        OutcomeResult::Succeeded => "succeeded",
        OutcomeResult::Failed => "failed",
        OutcomeResult::Aborted => "aborted",
    };
    Decided {
        rows,
        ending: (result.to_owned(), outcome.reason.clone(), outcome.actions),
    }
}

/// Equal decisions, taken on equal metrics.
fn assert_alike(label: &str, daemon: &Decided, experiment: &Decided) {
    assert_eq!(
        daemon.rows.len(),
        experiment.rows.len(),
        "{label}: {} decisions by the daemon, {} by the experiment\n{daemon:#?}\n{experiment:#?}",
        daemon.rows.len(),
        experiment.rows.len()
    );
    for (k, (d, e)) in daemon.rows.iter().zip(&experiment.rows).enumerate() {
        assert_eq!(d, e, "{label}: decision {k} differs (left: the daemon's)");
    }
    assert_eq!(
        daemon.ending, experiment.ending,
        "{label}: ended differently"
    );
}

/// The arms as the daemon's threads present them: holding at the stack's joints, or streaming
/// a motion whose remaining samples are queued.
struct Arms {
    shared: Shared,
    motion: VecDeque<[Joints; 2]>,
    plan_id: u64,
}

impl Arms {
    fn holding(q: [Joints; 2]) -> Arms {
        let arms = Arms {
            shared: Shared::default(),
            motion: VecDeque::new(),
            plan_id: 0,
        };
        arms.present(q, LoopMode::Holding);
        arms
    }

    fn present(&self, q: [Joints; 2], mode: LoopMode) {
        for (k, a) in self.shared.arms.iter().enumerate() {
            a.commanded.store(&CommandedState::at_rest(q[k]));
            a.mode.store(mode.code(), Ordering::Relaxed);
        }
    }

    fn start(&mut self, plan_id: u64, hold: usize, samples: &[[Joints; 2]], q: [Joints; 2]) {
        self.plan_id = plan_id;
        self.motion = std::iter::repeat_n(q, hold)
            .chain(samples.iter().skip(1).copied())
            .collect();
        for a in &self.shared.arms {
            a.plan_id.store(plan_id, Ordering::Relaxed);
        }
        self.present(q, LoopMode::Streaming);
    }

    /// One millisecond: the next sample of a streaming motion (None: holding). The last one
    /// leaves both arms holding with the plan finished.
    fn tick(&mut self) -> Option<[Joints; 2]> {
        let q = self.motion.pop_front()?;
        if self.motion.is_empty() {
            for a in &self.shared.arms {
                a.finished_plan_id.store(self.plan_id, Ordering::Relaxed);
            }
            self.present(q, LoopMode::Holding);
        } else {
            self.present(q, LoopMode::Streaming);
        }
        Some(q)
    }
}

fn daemon_side(
    planner: &Mutex<PlannerService>,
    config: &BilboConfig,
    cell: &Cell,
    seed: u64,
) -> Decided {
    let recordings = tempfile::tempdir().unwrap();
    let mut config = config.clone();
    config.control.recording_dir = recordings.path().display().to_string();
    let domain = domain_config(&unique_test_prefix()).unwrap();
    let node = NodeBuilder::new()
        .config(&domain)
        .create::<ipc::Service>()
        .unwrap();
    let names = ServiceNames::new("bilbo").unwrap();
    let plan_service = open::plan(&node, &names).unwrap();
    let plan_server = plan_service.server_builder().create().unwrap();
    let plan_client = plan_service.client_builder().create().unwrap();
    let settled_service = open::settled(&node, &names).unwrap();
    let settled_server = settled_service.server_builder().create().unwrap();
    let settled_client = settled_service.client_builder().create().unwrap();
    let events_service = open::events(&node, &names).unwrap();
    let events_sub = events_service.subscriber_builder().create().unwrap();
    let mut events = EventSink::new(open::publisher(&events_service, &qos::EVENTS).unwrap());

    let profile = config.bag(&cell.bag).unwrap();
    let name = Name::new(&profile.name).unwrap();
    let start_q = [config.arms.left.start_q, config.arms.right.start_q];
    let mut stack = OfflineStack::new(&config, profile, cell.state, seed, start_q).unwrap();
    stack.hold(REST_BEFORE_S);
    let mut arms = Arms::holding(stack.q());
    let mut runner = EpisodeRunner::new(&config);
    let checks = StartChecks {
        latched: None,
        stack_bag: None,
        sim_state: None,
    };
    let state = match cell.state {
        bilbo_surrogate::InitialState::Easy => InitialState::Easy,
        bilbo_surrogate::InitialState::Hard => InitialState::Hard,
    };
    let cmd = EpisodeCommand::start(
        1,
        name,
        state,
        wire_mode(cell.experiment),
        method_code(cell.method),
    );
    // The motions the planner answered, by plan id, until the runner asks to start one.
    let mut planned: Vec<(u64, Vec<[Joints; 2]>)> = Vec::new();
    let mut next_plan_id = 0u64;
    let delay_ms = config.control.start_delay_ms as usize;
    macro_rules! io {
        () => {
            EpisodeIo {
                config: &config,
                shared: &arms.shared,
                events: &mut events,
                planner: Some(&plan_client),
                settled: Some(&settled_client),
            }
        };
    }
    runner
        .start(&cmd, checks, stack.now_ns(), &mut io!())
        .unwrap();
    for _ in 0..MAX_EPISODE_MS {
        let now = stack.now_ns();
        // One supervisor cycle; the peers answer within it, as fast peers would, so the
        // runner is stepped again at the same time until nothing more is asked.
        loop {
            let mut requests = runner.step(now, &mut io!());
            while let Some(request) = requests.pop() {
                match request {
                    RunnerRequest::StartMotion {
                        request_id,
                        plan_id,
                        samples,
                    } => {
                        let k = planned.iter().position(|(id, _)| *id == plan_id).unwrap();
                        let (_, motion) = planned.remove(k);
                        assert_eq!(motion.len(), samples as usize, "request {request_id}");
                        arms.start(plan_id, delay_ms, &motion, stack.q());
                        requests.extend(runner.motion_started(
                            now,
                            request_id,
                            plan_id,
                            samples,
                            "started",
                            &mut io!(),
                        ));
                    }
                    RunnerRequest::FaultAndAbort(msg) => {
                        requests.extend(runner.abort(&msg, now, &mut io!()));
                    }
                    RunnerRequest::Watching(_) => {}
                }
            }
            // Perception's answers, measured now.
            let mut answered = 0;
            while let Some(active) = settled_server.receive().unwrap() {
                let request = *active.payload();
                let mut reply = stack.settled(request.frames, request.since_t_ns);
                reply.request_id = request.request_id;
                active.send_copy(reply).unwrap();
                answered += 1;
            }
            // The planner's, planned now from where the arms are commanded.
            while let Some(active) = plan_server.receive().unwrap() {
                let request = *active.payload();
                let motion = check_request(&request, &config).and_then(|checked| {
                    let mut service = planner.lock().unwrap_or_else(|p| p.into_inner());
                    service.plan(&checked)
                });
                let reply = match motion {
                    Ok(motion) => {
                        next_plan_id += 1;
                        let m = motion.motion();
                        let samples: Vec<[Joints; 2]> =
                            m.left.iter().zip(&m.right).map(|(l, r)| [*l, *r]).collect();
                        let reply = PlanReply::planned(
                            request.request_id,
                            next_plan_id,
                            samples.len() as u32,
                        );
                        planned.push((next_plan_id, samples));
                        reply
                    }
                    Err(e) => PlanReply::failed(
                        request.request_id,
                        PlanStatus::PlanningFailed,
                        &e.to_string(),
                    ),
                };
                active.send_copy(reply).unwrap();
                answered += 1;
            }
            // The events go to the recording (and to nobody else here).
            while events_sub.receive().unwrap().is_some() {}
            if answered == 0 {
                break;
            }
        }
        if !runner.running() {
            runner.finish_recording(stack.now_ns(), true, &arms.shared);
            return recorded(recordings.path());
        }
        match arms.tick() {
            Some(q) => stack.tick(q),
            None => stack.hold_until(now + 1_000_000),
        }
    }
    panic!(
        "{}: the episode did not end in {MAX_EPISODE_MS} ms",
        cell.label()
    );
}

#[test]
fn the_daemon_and_the_experiment_decide_alike_on_the_same_bags() {
    let config = bilbo_config::defaults().unwrap();
    let demos = load_demonstration(&DemoSource::Synthetic, &config, Instant::now()).unwrap();
    let mut service = PlannerService::new(config.clone(), demos, Settings::default()).unwrap();
    let pick = |label: &str| {
        paper_protocol()
            .into_iter()
            .find(|c| c.label() == label)
            .unwrap()
    };
    // One condition of each experiment: flings alone (tau-DMP), refinement alone, BILBO.
    let cells = [
        pick("fling_only/tau/A/hard"),
        pick("refine_only/opt/A/hard"),
        pick("bilbo/opt/C/hard"),
    ];
    let flings = plan_flings(&mut service, &cells);
    assert!(flings.iter().all(|f| f.error.is_none()), "{flings:?}");
    let planner = Mutex::new(service);
    let mut compared = 0;
    for cell in &cells {
        for repeat in 0..2 {
            let seed = episode_seed(2026, cell.index, repeat);
            let label = format!("{} seed {seed}", cell.label());
            let experiment = experiment_side(&planner, &config, cell, seed);
            let daemon = daemon_side(&planner, &config, cell, seed);
            assert!(experiment.rows.len() > 1, "{label}: no action");
            assert_alike(&label, &daemon, &experiment);
            compared += daemon.rows.len();
        }
    }
    eprintln!(
        "{compared} decisions compared over {} episodes",
        cells.len() * 2
    );
    assert!(compared >= 12, "only {compared} decisions compared");
}
