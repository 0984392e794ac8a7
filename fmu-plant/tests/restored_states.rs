//! Restored FMU states are validated like sets: a state with a NaN, an Inf or an
//! out-of-range value (checksum recomputed, as a hostile or buggy master could) is refused
//! naming the variable; a patched phase cannot bring up an instance without a plant; and a
//! good state restores an instance that had failed.

use fmi_export::model_description::fnv1a;
use fmi_export::{Context, Instance, Logger};
use fmu_plant::{vrs, PlantFmu};

fn instance() -> Instance<PlantFmu> {
    let ctx = Context { instance_name: "restore".into(), resources: None };
    let mut i = Instance::<PlantFmu>::new(Logger::silent("restore"), ctx).unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    i
}

/// The payload of a serialized state, patched by `f`, with its checksum recomputed.
fn patched(bytes: &[u8], f: impl FnOnce(&mut [u8])) -> Vec<u8> {
    let guid_len = u64::from_le_bytes(bytes[12..20].try_into().unwrap()) as usize;
    let p0 = 20 + guid_len + 8;
    let n = u64::from_le_bytes(bytes[p0 - 8..p0].try_into().unwrap()) as usize;
    let mut out = bytes.to_vec();
    f(&mut out[p0..p0 + n]);
    let sum = fnv1a(&out[p0..p0 + n], 0);
    out[p0 + n..p0 + n + 8].copy_from_slice(&sum.to_le_bytes());
    out
}

/// Offset of the Real with value reference `vr` in the payload (phase, times, flags first).
fn real_at(vr: u32) -> usize {
    1 + 8 + 8 + 1 + 8 + 1 + 8 + 4 + 8 * vr as usize
}

#[test]
fn non_finite_or_out_of_range_values_are_refused() {
    let mut i = instance();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    let good = i.save_state("get").unwrap();
    let q0 = vrs().q0;
    for (x, expect) in [(f64::NAN, "'q0[1]' = NaN (not finite)"), (1e9, "'q0[1]' = 1000000000, outside [-1000, 1000]")] {
        let bad = patched(&good, |p| p[real_at(q0)..real_at(q0) + 8].copy_from_slice(&x.to_bits().to_le_bytes()));
        let e = i.load_state("fmi2SetFMUstate", &bad).unwrap_err();
        assert!(e.contains(expect), "{e}");
    }
    let bad = patched(&good, |p| p[1..9].copy_from_slice(&f64::NAN.to_bits().to_le_bytes()));
    assert!(i.load_state("fmi2SetFMUstate", &bad).unwrap_err().contains("the time = NaN"));
    // a good state brings back the instance (the C layer had put it in the error state)
    i.phase = fmi_export::Phase::Error;
    i.load_state("fmi2SetFMUstate", &good).unwrap();
    i.do_step(0.0, 1e-3).unwrap();
}

#[test]
fn a_patched_phase_cannot_skip_initialization() {
    let mut i = instance();
    let before = i.save_state("get").unwrap(); // instantiated: no plant yet
    let bad = patched(&before, |p| p[0] = 2); // StepComplete
    let e = i.load_state("fmi2SetFMUstate", &bad).unwrap_err();
    assert!(e.contains("holds no plant state"), "{e}");
}
