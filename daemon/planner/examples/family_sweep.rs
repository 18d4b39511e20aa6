//! The planner on seeded families of ordinary inputs: prints the success rate per method and
//! family, and every failure with its reason.
//!
//! ```sh
//! cargo run --release -p bilbo-motion-planning --example family_sweep -- [--joint N] [--takes N] [--seed S]
//! ```
//!
//! Joint demonstrations need nothing else; the take families are derived from the real take
//! `bilbo-demo/10l_bag_flip.csv` in the data folder (`$BILBO_DATA_DIR` or `../shared/data`),
//! and are skipped with a message when it is absent.
#![allow(clippy::unwrap_used)]

#[path = "../tests/common/families.rs"]
mod families;

use std::time::Instant;

use bilbo_families::{
    TakeCase, joint_demo_family, one_change_variants, take_family, write_variant,
};
use bilbo_mocap::{DEFAULT_MAX_GAP_FRAMES, RigidBodyOptions, read_motive_csv};
use families::{METHODS, run_joint_case, run_take_case, summarise};
use rayon::prelude::*;

fn arg(args: &[String], name: &str, default: u64) -> u64 {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(|v| {
            v.parse()
                .unwrap_or_else(|_| panic!("{name} takes a whole number"))
        })
        .unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let joint = arg(&args, "--joint", 60) as usize;
    let takes = arg(&args, "--takes", 24) as usize;
    let seed = arg(&args, "--seed", 2026);
    let config = bilbo_config::defaults().expect("embedded defaults");
    let started = Instant::now();

    let envelope = config.planner_envelopes().0;
    // `--only NAME[,NAME]`: just these joint demos (e.g. to re-run a failure), no takes.
    let only: Option<Vec<String>> = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1))
        .map(|v| v.split(',').map(str::to_string).collect());
    let mut cases = joint_demo_family(seed, joint, &envelope);
    if let Some(names) = &only {
        cases.retain(|c| names.contains(&c.name));
    }
    let outcomes: Vec<_> = cases
        .par_iter()
        .flat_map_iter(|c| METHODS.iter().map(|&m| run_joint_case(c, m, &config)))
        .collect();
    print!(
        "{}",
        summarise(&format!("joint demos (seed {seed})"), &outcomes)
    );

    if only.is_some() {
        return;
    }
    let data = std::env::var_os("BILBO_DATA_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| bilbo_testdata::workspace_root().join("../shared/data"));
    let take = data.join("bilbo-demo/10l_bag_flip.csv");
    if !take.is_file() {
        println!("SKIPPED take families: {} is absent", take.display());
        return;
    }
    let names = [
        config.demonstration.left_body.as_str(),
        config.demonstration.right_body.as_str(),
    ];
    let source = read_motive_csv(&take, &RigidBodyOptions::bodies(names)).unwrap();
    let real = bilbo_motion_planning::joint_demos_from_motive(&take, &config).unwrap();
    println!(
        "the real take: IK largest joint speed left {:.2}, right {:.2} rad/s, DLS samples {:?}, fit {:?}, {:.1} ms",
        real.summary.ik_largest_velocity_rad_s[0],
        real.summary.ik_largest_velocity_rad_s[1],
        real.summary.ik_dls_samples,
        real.summary.fit,
        real.summary.elapsed_ms
    );
    let dir = tempfile::tempdir().unwrap();
    let named: Vec<TakeCase> = one_change_variants(DEFAULT_MAX_GAP_FRAMES)
        .into_iter()
        .map(|(name, variant)| TakeCase {
            name: name.to_string(),
            csv: write_variant(&source, names, &variant, seed).unwrap(),
            variant,
        })
        .collect();
    let random = take_family(&source, names, seed, takes, DEFAULT_MAX_GAP_FRAMES).unwrap();
    for (family, cases) in [
        ("takes, one change each", &named),
        ("takes, random", &random),
    ] {
        let outcomes: Vec<_> = cases
            .par_iter()
            .flat_map_iter(|c| {
                METHODS
                    .iter()
                    .map(|&m| run_take_case(c, m, &config, dir.path()))
            })
            .collect();
        print!("{}", summarise(family, &outcomes));
        let recovered = outcomes.iter().filter(|o| !o.warnings.is_empty()).count();
        println!("  ({recovered} plans carried warnings)");
    }
    println!("total {:.1} s", started.elapsed().as_secs_f64());
}
