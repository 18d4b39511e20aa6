//! The Python client (`clients/python`, iceoryx2 0.10.0's Python bindings) against the Rust
//! side:
//!
//! - its ctypes mirrors have the Rust wire types' type names, sizes, alignments and field
//!   offsets, and its code tables, flag bits, metric ranges and service names are the Rust ones
//!   (`python -m bilbo_client.layout` against `size_of`/`align_of`/`offset_of`/`ALL`);
//! - its own unit tests pass (including the ones over real shared memory);
//! - end to end, a Python script starts an episode through the real bilbo-control, follows the
//!   bag metrics and episode events, aborts, and everything it decoded equals what this test's
//!   Rust subscribers received at the same time.
//!
//! The interpreter is `$BILBO_PYTHON`, a python with `iceoryx2==0.10.0` installed
//! (`clients/python/requirements.txt`; `.ci/run` makes one). Without it each test prints
//! `SKIPPED` with the reason and passes, except under `CI=true`, where it fails.
#![allow(clippy::unwrap_used, clippy::missing_panics_doc)]

use std::collections::{BTreeMap, BTreeSet};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use bilbo_harness::Stack;
use bilbo_shm_types::metrics::Metric;
use bilbo_shm_types::open;
use bilbo_shm_types::{
    ArmLoopStatus, BagMetricsMsg, CommandCode, ControlStatus, EpisodeCommand, EpisodeEvent,
    EpisodeMode, EpisodePhase, EpisodeReply, EpisodeStage, EventKind, InitialState, LatencySummary,
    LoopMode, MethodCode, MetricValidity, MetricsModeCode, MetricsStatus, Name, ReplyStatus,
    ServiceNames, Text, WIRE_VERSION,
};
use iceoryx2::prelude::ZeroCopySend;

/// `$BILBO_PYTHON`, or `None` after saying why the test is skipped (a failure under CI).
fn python(test: &str) -> Option<PathBuf> {
    match std::env::var_os("BILBO_PYTHON").filter(|p| !p.is_empty()) {
        Some(p) => Some(PathBuf::from(p)),
        None => {
            let why = "BILBO_PYTHON is unset (a python with iceoryx2==0.10.0 installed: \
                       `python3 -m venv V && V/bin/pip install -r clients/python/requirements.txt`, \
                       then BILBO_PYTHON=V/bin/python)";
            assert!(
                std::env::var("CI").as_deref() != Ok("true"),
                "{test}: {why}; under CI=true the Python client must be tested"
            );
            eprintln!("SKIPPED {test}: {why}");
            None
        }
    }
}

/// `clients/python` of this checkout.
fn client_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../clients/python")
}

fn python_command(python: &Path) -> Command {
    let mut c = Command::new(python);
    c.current_dir(client_dir())
        .env("PYTHONPATH", client_dir())
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .stdin(Stdio::null());
    c
}

fn run(mut c: Command, what: &str) -> Output {
    let out = c
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot run {c:?}: {e}"));
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

// ---------------------------------------------------------------------------------------------
// Layout

/// One wire type as Rust lays it out.
#[derive(Debug, PartialEq)]
struct TypeLayout {
    type_name: String,
    size: usize,
    align: usize,
    /// (field, offset, size), in declaration order.
    fields: Vec<(String, usize, usize)>,
}

/// The top-level field names of a derived pretty `Debug` (4-space indented `name: ...` lines),
/// to prove that a hand-written field list below names every field.
fn debug_fields(pretty: &str) -> Vec<String> {
    pretty
        .lines()
        .filter(|l| l.starts_with("    ") && !l.starts_with("     "))
        .filter_map(|l| l.trim().split_once(':').map(|(name, _)| name.to_owned()))
        .collect()
}

macro_rules! layout {
    ($ty:ty, [$($f:ident),+ $(,)?]) => {{
        let v = <$ty>::default();
        #[allow(unsafe_code)]
        // SAFETY: `type_name` is `unsafe` only as a contract on implementors; reading it is sound.
        let type_name = unsafe { <$ty as ZeroCopySend>::type_name() }.to_owned();
        TypeLayout {
            type_name,
            size: size_of::<$ty>(),
            align: align_of::<$ty>(),
            fields: vec![$(
                (stringify!($f).to_owned(), core::mem::offset_of!($ty, $f), size_of_val(&v.$f)),
            )+],
        }
    }};
}

/// Every type the Python client mirrors, by its Python class name.
fn rust_layouts() -> BTreeMap<&'static str, TypeLayout> {
    let mut m = BTreeMap::new();
    m.insert("Name", layout!(Name, [len, bytes]));
    m.insert("Text", layout!(Text, [len, bytes]));
    let metrics = layout!(
        BagMetricsMsg,
        [
            version,
            status,
            frame_number,
            t_ns,
            validity,
            mode,
            open,
            refine,
            reserved,
            n_in,
            n_valid,
            n_box_outliers,
            n_duplicates,
            n_outliers,
            n_filtered,
            n_rim,
            hull2d_nverts,
            volume_l,
            area_ch_cm2,
            alpha,
            area_alpha_cm2,
            elongation,
            delta_elongation,
            area_ratio,
            volume_ratio,
            autobag_area_cm2,
            autobag_elongation,
        ]
    );
    m.insert("BagMetricsMsg", metrics);
    m.insert(
        "EpisodeCommand",
        layout!(
            EpisodeCommand,
            [
                version, command, state, mode, method, request_id, bag, reserved
            ]
        ),
    );
    m.insert(
        "EpisodeReply",
        layout!(
            EpisodeReply,
            [
                version,
                status,
                phase,
                stage,
                reserved,
                request_id,
                episode_id,
                actions_done,
                text
            ]
        ),
    );
    m.insert(
        "EpisodeEvent",
        layout!(
            EpisodeEvent,
            [
                version,
                kind,
                stage,
                has_metrics,
                reserved,
                seq,
                t_ns,
                episode_id,
                action_index,
                reserved2,
                metrics,
                text,
                reserved3
            ]
        ),
    );
    m.insert(
        "LatencySummary",
        layout!(LatencySummary, [count, p50_ns, p99_ns, p99_9_ns, max_ns]),
    );
    m.insert(
        "ArmLoopStatus",
        layout!(
            ArmLoopStatus,
            [
                mode,
                realtime,
                reserved,
                cycles,
                missed_deadlines,
                overruns,
                prevented,
                stops,
                plan_id,
                finished_plan_id,
                sample,
                samples,
                wakeup_latency,
                period_error,
                compute_time
            ]
        ),
    );
    m.insert(
        "ControlStatus",
        layout!(
            ControlStatus,
            [
                version, pid, seq, t_ns, uptime_ns, accepted, rejected, arms, last_fault
            ]
        ),
    );
    // The hand-written lists above name every field, in order (`FixedText` has a custom
    // `Debug`; its two fields are covered by its size, 4 + capacity).
    let debug = [
        ("BagMetricsMsg", format!("{:#?}", BagMetricsMsg::default())),
        (
            "EpisodeCommand",
            format!("{:#?}", EpisodeCommand::default()),
        ),
        ("EpisodeReply", format!("{:#?}", EpisodeReply::default())),
        ("EpisodeEvent", format!("{:#?}", EpisodeEvent::default())),
        (
            "LatencySummary",
            format!("{:#?}", LatencySummary::default()),
        ),
        ("ArmLoopStatus", format!("{:#?}", ArmLoopStatus::default())),
        ("ControlStatus", format!("{:#?}", ControlStatus::default())),
    ];
    for (ty, pretty) in debug {
        let listed: Vec<String> = m[ty].fields.iter().map(|f| f.0.clone()).collect();
        assert_eq!(
            listed,
            debug_fields(&pretty),
            "{ty}: this test's field list is not the struct's"
        );
    }
    m
}

macro_rules! codes {
    ($($ty:ident),+ $(,)?) => {{
        let mut m: BTreeMap<String, BTreeSet<(String, u64)>> = BTreeMap::new();
        $(
            m.insert(
                stringify!($ty).to_owned(),
                $ty::ALL.iter().map(|v| (v.name().to_owned(), u64::from(v.code()))).collect(),
            );
        )+
        m
    }};
}

macro_rules! flags {
    ($($ty:ident),+ $(,)?) => {{
        let mut m: BTreeMap<String, BTreeSet<(String, u64)>> = BTreeMap::new();
        $(
            m.insert(
                stringify!($ty).to_owned(),
                $ty::ALL
                    .iter()
                    .map(|(f, n)| ((*n).to_owned(), u64::from(f.bits().trailing_zeros())))
                    .collect(),
            );
        )+
        m
    }};
}

/// `python -m bilbo_client.layout`, split into tab-separated fields.
fn python_layout(python: &Path) -> Vec<Vec<String>> {
    let mut c = python_command(python);
    c.args(["-m", "bilbo_client.layout"]);
    let out = run(c, "python -m bilbo_client.layout");
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| l.split('\t').map(str::to_owned).collect())
        .collect()
}

fn num(s: &str) -> usize {
    s.parse()
        .unwrap_or_else(|e| panic!("layout: {s:?} is not a number: {e}"))
}

#[test]
fn the_python_ctypes_layouts_codes_and_names_are_the_rust_wire_contract() {
    let Some(python) =
        python("the_python_ctypes_layouts_codes_and_names_are_the_rust_wire_contract")
    else {
        return;
    };
    let lines = python_layout(&python);
    let mut types: BTreeMap<String, TypeLayout> = BTreeMap::new();
    let mut codes: BTreeMap<String, BTreeSet<(String, u64)>> = BTreeMap::new();
    let mut flags: BTreeMap<String, BTreeSet<(String, u64)>> = BTreeMap::new();
    let mut services = BTreeMap::new();
    let mut capacities = BTreeMap::new();
    let mut ranges = BTreeMap::new();
    let mut version = None;
    for l in &lines {
        match l.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
            ["wire_version", v] => version = Some(num(v)),
            ["type", ty, name, size, align] => {
                types.insert(
                    (*ty).to_owned(),
                    TypeLayout {
                        type_name: (*name).to_owned(),
                        size: num(size),
                        align: num(align),
                        fields: Vec::new(),
                    },
                );
            }
            ["field", ty, f, offset, size] => types
                .get_mut(*ty)
                .unwrap_or_else(|| panic!("field of undeclared type {ty}"))
                .fields
                .push(((*f).to_owned(), num(offset), num(size))),
            ["code", ty, name, code] => {
                codes
                    .entry((*ty).to_owned())
                    .or_default()
                    .insert(((*name).to_owned(), num(code) as u64));
            }
            ["flag", ty, name, bit] => {
                flags
                    .entry((*ty).to_owned())
                    .or_default()
                    .insert(((*name).to_owned(), num(bit) as u64));
            }
            ["service", what, name] => {
                services.insert((*what).to_owned(), (*name).to_owned());
            }
            ["capacity", ty, n] => {
                capacities.insert((*ty).to_owned(), num(n));
            }
            ["range", metric, lo, hi] => {
                let f = |s: &str| -> f64 { s.parse().unwrap() };
                ranges.insert((*metric).to_owned(), (f(lo), f(hi)));
            }
            other => panic!("unexpected layout line {other:?}"),
        }
    }

    assert_eq!(version, Some(WIRE_VERSION as usize), "wire version");
    let rust = rust_layouts();
    assert_eq!(
        types.keys().map(String::as_str).collect::<Vec<_>>(),
        rust.keys().copied().collect::<Vec<_>>(),
        "the Python client mirrors exactly these types"
    );
    for (ty, r) in &rust {
        let p = &types[*ty];
        assert_eq!(p.type_name, r.type_name, "{ty}: iceoryx2 type name");
        assert_eq!(
            (p.size, p.align),
            (r.size, r.align),
            "{ty}: size, alignment"
        );
        assert_eq!(
            p.fields, r.fields,
            "{ty}: fields (name, offset, size) in order"
        );
    }

    let rust_codes = codes!(
        CommandCode,
        InitialState,
        EpisodeMode,
        EpisodeStage,
        EpisodePhase,
        ReplyStatus,
        EventKind,
        MethodCode,
        MetricsModeCode,
        LoopMode,
    );
    assert_eq!(codes, rust_codes, "code tables (name, code)");
    let rust_flags = flags!(MetricsStatus, MetricValidity);
    assert_eq!(flags, rust_flags, "flag sets (name, bit)");

    let names = ServiceNames::new("bilbo").unwrap();
    let rust_services: BTreeMap<String, String> = [
        ("bag_metrics", names.bag_metrics()),
        ("events", names.events()),
        ("episode", names.episode()),
        ("status", names.status()),
    ]
    .into_iter()
    .map(|(w, n)| (w.to_owned(), n.as_str().to_owned()))
    .collect();
    assert_eq!(services, rust_services, "service names");

    assert_eq!(capacities["Name"], bilbo_shm_types::text::NAME_CAPACITY);
    assert_eq!(capacities["Text"], bilbo_shm_types::text::TEXT_CAPACITY);
    let rust_ranges: BTreeMap<String, (f64, f64)> = Metric::ALL
        .iter()
        .map(|m| (m.name().to_owned(), m.range()))
        .collect();
    assert_eq!(ranges, rust_ranges, "metric ranges");
    eprintln!(
        "python layout: {} types, {} fields, {} codes, {} flags match the Rust side",
        rust.len(),
        rust.values().map(|t| t.fields.len()).sum::<usize>(),
        rust_codes.values().map(BTreeSet::len).sum::<usize>(),
        rust_flags.values().map(BTreeSet::len).sum::<usize>()
    );
}

#[test]
fn the_python_client_unit_tests_pass() {
    let Some(python) = python("the_python_client_unit_tests_pass") else {
        return;
    };
    let mut c = python_command(&python);
    c.args(["-m", "unittest", "discover", "-s", "tests", "-t", "."]);
    let out = run(c, "the Python unit tests");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("\nOK"), "{stderr}");
    assert!(
        !stderr.contains("skipped"),
        "BILBO_PYTHON must have iceoryx2 0.10.0, so that no test is skipped:\n{}\n{stderr}",
        String::from_utf8_lossy(&out.stdout)
    );
}

// ---------------------------------------------------------------------------------------------
// End to end

const T: Duration = Duration::from_secs(60);
/// A watchdog for the whole script (a debug build plans the first fling in ~20 s on a 2-core
/// VM); not a performance bound.
const SCRIPT_WATCHDOG: Duration = Duration::from_secs(900);

/// The same escaping as the script's `escape`.
fn escape(s: &str) -> String {
    s.replace('\\', "\\\\")
        .replace('\t', "\\t")
        .replace('\n', "\\n")
}

fn py_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "None".to_owned(), py_float)
}

fn py_bool(v: Option<bool>) -> String {
    match v {
        None => "None".to_owned(),
        Some(true) => "True".to_owned(),
        Some(false) => "False".to_owned(),
    }
}

/// A float as Python's `repr` prints it, compared by value: parse the Python text instead.
fn py_float(v: f64) -> String {
    format!("{v:?}")
}

/// The script's `metrics` line of `m`, with the floats left as Rust values for comparison.
fn metrics_fields(m: &BagMetricsMsg) -> Vec<String> {
    let mut v = vec![m.frame_number.to_string(), m.t_ns.to_string()];
    v.extend(Metric::ALL.iter().map(|&k| py_opt(m.get(k))));
    v.push(py_bool(m.open()));
    v.push(py_bool(m.refine()));
    v.extend(
        [
            m.n_in,
            m.n_valid,
            m.n_box_outliers,
            m.n_duplicates,
            m.n_outliers,
            m.n_filtered,
            m.n_rim,
            m.hull2d_nverts,
        ]
        .iter()
        .map(u32::to_string),
    );
    let status: Vec<&str> = MetricsStatus::from_bits(m.status)
        .unwrap()
        .names()
        .collect();
    v.push(if status.is_empty() {
        "-".to_owned()
    } else {
        status.join(",")
    });
    v
}

/// Python's text of a field against Rust's: floats by value (Python's shortest repr parses
/// to the same f64), everything else as text.
fn same_field(python: &str, rust: &str) -> bool {
    if python == rust {
        return true;
    }
    match (python.parse::<f64>(), rust.parse::<f64>()) {
        (Ok(a), Ok(b)) => a.to_bits() == b.to_bits(),
        _ => false,
    }
}

fn event_fields(e: &EpisodeEvent) -> Vec<String> {
    vec![
        e.seq.to_string(),
        EventKind::from_code(e.kind).unwrap().name().to_owned(),
        EpisodeStage::from_code(e.stage).unwrap().name().to_owned(),
        e.episode_id.to_string(),
        e.action_index.to_string(),
        e.metrics()
            .map_or_else(|| "-".to_owned(), |m| m.frame_number.to_string()),
        escape(e.text.as_str().unwrap()),
    ]
}

/// Reads a child's pipe to the end on a thread of its own (so a full pipe never blocks it).
fn drain(mut pipe: impl Read + Send + 'static) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut s = String::new();
        let _ = pipe.read_to_string(&mut s);
        s
    })
}

#[test]
fn a_python_client_starts_and_aborts_an_episode_and_decodes_what_rust_receives() {
    let Some(python) =
        python("a_python_client_starts_and_aborts_an_episode_and_decodes_what_rust_receives")
    else {
        return;
    };
    let mut s = Stack::new();
    let recordings = s.path("recordings");
    let recording_dir = format!("control.recording_dir={}", recordings.display());
    s.spawn_arm("left", &[]);
    s.spawn_arm("right", &[]);
    // A shared 2-core VM planning an Opt-DMP fling in a debug build starves the other
    // processes for more than the production heartbeat bounds (1 s) now and then; the bound
    // logic itself is tested with a simulated clock in bilbo-control-core.
    let control = s.spawn_control(&[
        "--set",
        &recording_dir,
        "--set",
        "control.max_perception_age_ms=10000",
        "--set",
        "control.max_planner_age_ms=10000",
    ]);
    s.spawn("bilbo-planner", &[]);
    s.spawn("bilbo-perception", &["--bag", "A"]);
    s.spawn(
        "bilbo-sim-mocap",
        &["--bag", "A", "--state", "hard", "--seed", "1"],
    );
    s.wait_holding(T);
    let control_pid = s.proc(control).pid();

    // This test's own view of the two streams, attached before the script starts.
    let events_service = open::events(s.node(), &s.names).unwrap();
    let events = events_service.subscriber_builder().create().unwrap();
    let metrics_service = open::bag_metrics(s.node(), &s.names).unwrap();
    let metrics = metrics_service.subscriber_builder().create().unwrap();

    let script = client_dir().join("tests/e2e_episode.py");
    let mut child = python_command(&python)
        .arg(&script)
        .args(["--domain", &s.domain, "--prefix", "bilbo"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run {} {}: {e}", python.display(), script.display()));
    let stdout = drain(child.stdout.take().unwrap());
    let stderr = drain(child.stderr.take().unwrap());
    let mut rust_events: BTreeMap<u64, EpisodeEvent> = BTreeMap::new();
    let mut rust_metrics: BTreeMap<u64, BagMetricsMsg> = BTreeMap::new();
    let started = Instant::now();
    let status = loop {
        while let Some(sample) = events.receive().unwrap() {
            let e = *sample.payload();
            e.validate().expect("the control's events are valid");
            rust_events.insert(e.seq, e);
        }
        while let Some(sample) = metrics.receive().unwrap() {
            let m = *sample.payload();
            m.validate().expect("perception's metrics are valid");
            rust_metrics.insert(m.frame_number, m);
        }
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > SCRIPT_WATCHDOG {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "the Python script did not finish within {SCRIPT_WATCHDOG:?}\n{}\n{}\n{}",
                stdout.join().unwrap(),
                stderr.join().unwrap(),
                s.logs()
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let stdout = stdout.join().unwrap();
    let stderr = stderr.join().unwrap();
    assert!(
        status.success(),
        "the Python script failed ({status}):\n{stderr}\n{}",
        s.logs()
    );
    let lines: Vec<Vec<&str>> = stdout.lines().map(|l| l.split('\t').collect()).collect();
    let first = |kind: &str| {
        lines
            .iter()
            .find(|l| l[0] == kind)
            .unwrap_or_else(|| panic!("no {kind:?} line in:\n{stdout}"))
    };

    // The status blackboard it read is this stack's control.
    assert_eq!(first("status")[1], control_pid.to_string(), "{stdout}");
    assert!(first("rejected")[1].contains("unknown bag"), "{stdout}");
    let episode: u64 = first("started")[1].parse().unwrap();
    let aborted = first("aborted");
    assert_eq!(aborted[1], episode.to_string());
    assert_eq!(aborted[2], EpisodePhase::Aborted.name());

    // Events: exactly the episode's events Rust received, up to its end, decoded identically.
    let py_events: Vec<&Vec<&str>> = lines.iter().filter(|l| l[0] == "event").collect();
    let rust_episode: Vec<&EpisodeEvent> = rust_events
        .values()
        .filter(|e| e.episode_id == episode)
        .collect();
    let end = rust_episode
        .iter()
        .position(|e| e.kind == EventKind::EpisodeAborted.code())
        .expect("Rust saw the episode end aborted");
    assert_eq!(
        py_events.iter().map(|l| l[1]).collect::<Vec<_>>(),
        rust_episode[..=end]
            .iter()
            .map(|e| e.seq.to_string())
            .collect::<Vec<_>>(),
        "Python saw every event of episode {episode}, in order"
    );
    for l in &py_events {
        let seq: u64 = l[1].parse().unwrap();
        assert_eq!(l[1..], event_fields(&rust_events[&seq]), "event {seq}");
    }
    let kinds: BTreeSet<&str> = py_events.iter().map(|l| l[2]).collect();
    for k in [
        EventKind::EpisodeStarted,
        EventKind::MetricsMeasured,
        EventKind::ActionPlanned,
        EventKind::ActionStarted,
        EventKind::EpisodeAborted,
    ] {
        assert!(kinds.contains(k.name()), "no {} event: {kinds:?}", k.name());
    }

    // Metrics: every frame both received is decoded identically, field for field.
    let py_metrics: Vec<&Vec<&str>> = lines.iter().filter(|l| l[0] == "metrics").collect();
    let mut compared = 0;
    for l in &py_metrics {
        let frame: u64 = l[1].parse().unwrap();
        if let Some(m) = rust_metrics.get(&frame) {
            let rust = metrics_fields(m);
            assert_eq!(l.len() - 1, rust.len(), "frame {frame}: {l:?}");
            for (i, (p, r)) in l[1..].iter().zip(&rust).enumerate() {
                assert!(
                    same_field(p, r),
                    "frame {frame}, field {i}: Python {p}, Rust {r}"
                );
            }
            compared += 1;
        }
    }
    assert!(
        compared > 0,
        "no metrics frame was received by both ({} Python, {} Rust)",
        py_metrics.len(),
        rust_metrics.len()
    );
    let done = first("done");
    eprintln!(
        "python client: episode {episode}, {} events and {} metrics frames decoded; {compared} \
         frames compared field by field with Rust's; control's last fault: {}",
        py_events.len(),
        py_metrics.len(),
        done[3]
    );
}
