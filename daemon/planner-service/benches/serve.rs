//! What one plan request costs once the demonstration is loaded: a dynamic primitive whose fling
//! is kept (the approach with its midpoint-speed check, the verification of both arms, the
//! wire samples), a refinement step, and the first plan of each method (the fling itself).
//!
//! Run: `cargo bench -p bilbo-planner-service --bench serve`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use bilbo_config::{BilboConfig, Method};
use bilbo_planner_service::{
    CheckedRequest, DemoSource, PlannerService, Settings, Task, load_demonstration,
};
use criterion::{Criterion, criterion_group, criterion_main};

fn request(task: Task, config: &BilboConfig) -> CheckedRequest {
    CheckedRequest {
        request_id: 1,
        task,
        start: [config.arms.left.start_q, config.arms.right.start_q],
        bag: "A".into(),
    }
}

fn service(config: &BilboConfig) -> PlannerService {
    let demos = load_demonstration(&DemoSource::Synthetic, config, Instant::now())
        .expect("the synthetic demonstration loads");
    PlannerService::new(config.clone(), demos, Settings::default()).expect("default settings")
}

fn serve(c: &mut Criterion) {
    let config = bilbo_config::defaults().expect("embedded defaults");
    let mut kept = service(&config);
    kept.fling(Method::Opt).expect("the Opt fling plans");
    let fling = request(Task::DynamicPrimitive(Method::Opt), &config);
    let refine = request(Task::Refinement { step_m: 0.01 }, &config);

    let mut g = c.benchmark_group("request");
    g.sample_size(20).measurement_time(Duration::from_secs(10));
    g.bench_function(
        "dynamic primitive, fling kept (opt, approach from the start pose)",
        |b| b.iter(|| black_box(kept.plan(black_box(&fling)).expect("plans"))),
    );
    g.bench_function("refinement step +1 cm", |b| {
        b.iter(|| black_box(kept.plan(black_box(&refine)).expect("plans")))
    });
    let served = kept.plan(&fling).expect("plans");
    g.bench_function(
        "wire samples of the opt dynamic primitive (10151 samples)",
        |b| b.iter(|| black_box(served.wire_samples())),
    );
    g.finish();

    let mut g = c.benchmark_group("startup");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("synthetic demonstration to joint demos", |b| {
        b.iter(|| {
            black_box(
                load_demonstration(&DemoSource::Synthetic, &config, Instant::now()).expect("loads"),
            )
        })
    });
    for method in [Method::Opt, Method::Tau, Method::Tc] {
        g.bench_function(format!("first {} fling", method.name()), |b| {
            b.iter_batched(
                || service(&config),
                |mut s| {
                    s.fling(method).expect("plans");
                    s
                },
                criterion::BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, serve);
criterion_main!(benches);
