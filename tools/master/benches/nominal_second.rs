//! One nominal second (1000 communication steps of the nominal scenario's SSP) under each
//! master protocol: the loop only (between iterations the instances are reset and
//! initialized again, untimed). The SSP is target/ssp/nominal.ssp, written (or found up to
//! date) by the harness (`.venv/bin/amfmu ssp nominal`, after the FMUs are packaged when
//! missing), or the file AMFMU_SSP names.

use amfmu_master::{run, Master, Options, Plan, System};
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::{Path, PathBuf};
use std::time::Duration;

fn ssp() -> PathBuf {
    if let Some(p) = std::env::var_os("AMFMU_SSP") {
        return PathBuf::from(p);
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    for id in ["AerialManipulatorPlant", "AerialManipulatorController", "WrenchSource"] {
        if !target.join("fmu").join(format!("{id}.fmu")).is_file() {
            let spec = fmu_packager::spec(id).unwrap_or_else(|| panic!("the packager does not know {id}"));
            fmu_packager::package(spec, None).unwrap_or_else(|e| panic!("packaging {id}: {e}"));
        }
    }
    let amfmu = root.join(".venv/bin/amfmu");
    let out = target.join("ssp");
    let status = std::process::Command::new(&amfmu)
        .args(["--fmu-dir", target.join("fmu").to_str().unwrap(), "ssp", "nominal", "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap_or_else(|e| panic!("{}: {e} (set up the venv with tools/setup.sh, or set AMFMU_SSP)", amfmu.display()));
    assert!(status.success(), "amfmu ssp nominal failed");
    out.join("nominal.ssp")
}

fn nominal_second(c: &mut Criterion) {
    let path = ssp();
    let mut sys = System::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let plan = Plan::connectors(&sys);
    let mut g = c.benchmark_group("nominal_1s");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(4));
    let mut fresh = true;
    for master in Master::ALL {
        let opt = Options { master, t_end: Some(1.0), strict: false, time_fmus: false };
        g.bench_function(master.name(), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    if !fresh {
                        sys.reset().unwrap_or_else(|e| panic!("{e}"));
                    }
                    fresh = false;
                    let o = run(&mut sys, &plan, &opt).unwrap_or_else(|e| panic!("{e}"));
                    assert!(!o.diverged, "{}", o.reason);
                    total += Duration::from_secs_f64(o.wall_time);
                }
                total
            })
        });
    }
    g.finish();
}

criterion_group!(benches, nominal_second);
criterion_main!(benches);
