//! The FMUs under hostile input (the plant, the controller and the Trajectory source, by the
//! seed modulo 3): seeded random FMI 2.0 call sequences with hostile values,
//! each case in a child process (this test binary re-run with `FUZZ_CHILD`), against four
//! rules: no crash (signal, non-zero exit or a caught panic, fmi2Fatal), no call past 1 s and
//! no case past its time limit, no non-finite Real read with fmi2OK, no non-OK status without
//! a log message. A failing case is shrunk to a minimal call sequence.
//!
//! CI runs a slice (`FUZZ_CASES`, default 200); the long run is
//! `FUZZ_CASES=10000 cargo test --release -p fmu-controller --test fuzz -- --nocapture`
//! (`FUZZ_SEED` shifts the seeds).

use fmi_export::fmi_sys::fmi2::*;
use fmi_export::model_description::VarType;
use fmi_export::{api, FmuModel};
use fmu_controller::ControllerFmu;
use fmu_plant::PlantFmu;
use fmu_trajectory::TrajectoryFmu;
use std::cell::Cell;
use std::ffi::{c_char, c_void, CString};
use std::process::Command;
use std::time::{Duration, Instant};

const CALL_BOUND: Duration = Duration::from_secs(1);
const CASE_LIMIT: Duration = Duration::from_secs(30);

/// xorshift64*: seeded, reproducible.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len())]
    }
}

/// Values a hostile master might send.
const VALUES: [f64; 16] =
    [0.0, -0.0, 1.0, -1.0, 0.5, 1e-3, 2.0, 1e3, -1e3, 1e6, 1e154, -1e308, 1e308, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

thread_local! {
    static MESSAGES: Cell<usize> = const { Cell::new(0) };
}

/// The FMUs log with format "%s" and the message as the one variadic argument, which the
/// x86-64 and AArch64 calling conventions pass like a sixth fixed one.
unsafe extern "C" fn logger(
    _env: *mut c_void,
    _name: *const c_char,
    _status: fmi2Status,
    _cat: *const c_char,
    _fmt: *const c_char,
    _msg: *const c_char,
) {
    MESSAGES.with(|m| m.set(m.get() + 1));
}

/// One call of a case: which, and the raw choices its arguments come from.
#[derive(Clone, Copy, Debug)]
struct Call {
    kind: usize,
    a: u64,
    b: u64,
    c: u64,
}

const KINDS: usize = 14;

fn case_calls(seed: u64) -> Vec<Call> {
    let mut r = Rng::new(seed);
    let call = |kind: usize, r: &mut Rng| Call { kind, a: r.next(), b: r.next(), c: r.next() };
    // mostly a legal life cycle (instantiate, set up, initialize with hostile parameters,
    // then sets, steps, reads and FMU states), now and then any call at all
    let mut calls = vec![call(0, &mut r), call(1, &mut r), call(2, &mut r)];
    for _ in 0..r.below(6) {
        let k = r.pick(&[4, 4, 4, 6, 7, 5, 4, 6, 7, 8]);
        calls.push(call(k, &mut r));
    }
    calls.push(call(3, &mut r));
    for _ in 0..5 + r.below(60) {
        let k = if r.below(8) == 0 { r.below(KINDS) } else { r.pick(&[4, 4, 5, 9, 9, 9, 5, 10, 11, 12, 6]) };
        calls.push(call(k, &mut r));
    }
    calls
}

/// What a child found: the rule broken, at which call.
fn run_calls<M: FmuModel>(calls: &[Call], keep: &dyn Fn(usize) -> bool) -> Result<(), String> {
    let d = M::description();
    let vars = &d.table.vars;
    let reals: Vec<u32> = vars.iter().filter(|v| v.ty == VarType::Real).map(|v| v.vr).collect();
    let bools: Vec<u32> = vars.iter().filter(|v| v.ty == VarType::Boolean).map(|v| v.vr).collect();
    let ints: Vec<u32> = vars.iter().filter(|v| v.ty == VarType::Integer).map(|v| v.vr).collect();
    let strs: Vec<u32> = vars.iter().filter(|v| v.ty == VarType::String).map(|v| v.vr).collect();
    let inputs: Vec<u32> = d.table.inputs();
    let cb = fmi2CallbackFunctions {
        // SAFETY: see `logger`: the same registers as the variadic type on these platforms.
        logger: Some(unsafe {
            std::mem::transmute::<*const (), unsafe extern "C" fn(*mut c_void, fmi2String, fmi2Status, fmi2String, fmi2String, ...)>(
                logger as *const (),
            )
        }),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    };
    let name = CString::new("fuzz").unwrap();
    let guid = CString::new(d.guid.clone()).unwrap();
    let mut c: fmi2Component = std::ptr::null_mut();
    let mut t = 0.0;
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    let mut buf = vec![0u8; 0];
    let mut errored = false;
    for (k, call) in calls.iter().enumerate() {
        if !keep(k) {
            continue;
        }
        let mut r = Rng::new(call.a ^ call.b.rotate_left(17) ^ call.c.rotate_left(39));
        if errored && r.below(4) != 0 {
            // a master that recovers: reset and initialize again (or restore a state)
            // SAFETY: as below.
            let s = unsafe {
                if !state.is_null() && r.below(2) == 0 {
                    api::set_fmu_state::<M>(c, state)
                } else {
                    let mut s = api::reset::<M>(c);
                    s = s.max(api::setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0));
                    s = s.max(api::enter_initialization_mode::<M>(c));
                    s.max(api::exit_initialization_mode::<M>(c))
                }
            };
            t = 0.0;
            errored = s >= fmi2Status_fmi2Error;
            if s == fmi2Status_fmi2Fatal {
                return Err(format!("recovery before call {k}: fmi2Fatal"));
            }
        }
        let before = MESSAGES.with(|m| m.get());
        let t0 = Instant::now();
        let mut finite_check: Option<Vec<f64>> = None;
        // SAFETY: the instance is created here and used only by these calls; NULL is legal
        // for every entry point (it gets fmi2Error).
        let status: Option<fmi2Status> = unsafe {
            match call.kind {
                0 => {
                    if !c.is_null() {
                        api::free_instance::<M>(c);
                    }
                    c = api::instantiate::<M>(name.as_ptr(), fmi2Type_fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), &cb, 0, 0);
                    t = 0.0;
                    None
                }
                1 => {
                    let start = if r.below(8) == 0 { r.pick(&VALUES) } else { 0.0 };
                    t = start;
                    let stop_defined = (r.below(4) == 0) as i32;
                    Some(api::setup_experiment::<M>(c, 0, 0.0, start, stop_defined, r.pick(&VALUES).abs()))
                }
                2 => Some(api::enter_initialization_mode::<M>(c)),
                3 => Some(api::exit_initialization_mode::<M>(c)),
                4 => {
                    let n = 1 + r.below(8);
                    let vr: Vec<u32> = (0..n)
                        .map(|_| match r.below(20) {
                            0 => 1_000_000,
                            1..=10 if !inputs.is_empty() => r.pick(&inputs),
                            _ => r.pick(&reals),
                        })
                        .collect();
                    let v: Vec<f64> = (0..n)
                        .map(|_| if r.below(3) == 0 { r.pick(&VALUES) } else { (r.next() as f64 / u64::MAX as f64 - 0.5) * 4.0 })
                        .collect();
                    Some(api::set_real::<M>(c, vr.as_ptr(), n, v.as_ptr()))
                }
                5 => {
                    let mut out = vec![0.0; reals.len()];
                    let s = api::get_real::<M>(c, reals.as_ptr(), reals.len(), out.as_mut_ptr());
                    if s == fmi2Status_fmi2OK {
                        finite_check = Some(out);
                    }
                    Some(s)
                }
                6 if !bools.is_empty() => {
                    let vr = [r.pick(&bools)];
                    Some(api::set_boolean::<M>(c, vr.as_ptr(), 1, [r.below(2) as i32].as_ptr()))
                }
                7 if !ints.is_empty() => {
                    let vr = [r.pick(&ints)];
                    let x = r.pick(&[0, 1, -1, 5, 1_000_000, i32::MAX, i32::MIN]);
                    Some(api::set_integer::<M>(c, vr.as_ptr(), 1, [x].as_ptr()))
                }
                8 if !strs.is_empty() => {
                    let vr = [r.pick(&strs)];
                    let s = CString::new(r.pick(&["", "/nonexistent.urdf", "/dev/null", "not a path\u{1}", "/etc/passwd"])).unwrap();
                    Some(api::set_string::<M>(c, vr.as_ptr(), 1, [s.as_ptr()].as_ptr()))
                }
                9 => {
                    let h = r.pick(&[1e-3, 1e-3, 1e-3, 1e-2, 0.1, 1.0, 0.0, -1e-3, 1e-9, 1e9, f64::NAN]);
                    let at = if r.below(10) == 0 { r.pick(&VALUES) } else { t };
                    let s = api::do_step::<M>(c, at, h, 1);
                    if s == fmi2Status_fmi2OK {
                        t = at + h;
                    }
                    Some(s)
                }
                10 => Some(api::get_fmu_state::<M>(c, &mut state)),
                11 => Some(api::set_fmu_state::<M>(c, state)),
                12 => {
                    // serialize, perhaps corrupt a byte, deserialize and restore
                    let mut size = 0usize;
                    let s = api::serialized_fmu_state_size::<M>(c, state, &mut size);
                    if s != fmi2Status_fmi2OK || size == 0 || size > 1 << 24 {
                        Some(s)
                    } else {
                        buf.resize(size, 0);
                        let s = api::serialize_fmu_state::<M>(c, state, buf.as_mut_ptr() as *mut fmi2Byte, size);
                        if s != fmi2Status_fmi2OK {
                            Some(s)
                        } else {
                            if r.below(2) == 0 {
                                let i = r.below(size);
                                buf[i] ^= 1 << r.below(8);
                            }
                            let mut restored: fmi2FMUstate = std::ptr::null_mut();
                            let s = api::deserialize_fmu_state::<M>(c, buf.as_ptr() as *const fmi2Byte, size, &mut restored);
                            if s == fmi2Status_fmi2OK {
                                let s2 = api::set_fmu_state::<M>(c, restored);
                                api::free_fmu_state::<M>(c, &mut restored);
                                Some(s2)
                            } else {
                                Some(s)
                            }
                        }
                    }
                }
                _ => Some(match r.below(3) {
                    0 => api::terminate::<M>(c),
                    1 => {
                        t = 0.0;
                        api::reset::<M>(c)
                    }
                    _ => api::free_fmu_state::<M>(c, &mut state),
                }),
            }
        };
        let took = t0.elapsed();
        if took > CALL_BOUND {
            return Err(format!("call {k} ({call:?}) took {took:?}"));
        }
        if let Some(s) = status {
            errored = s >= fmi2Status_fmi2Error;
            if s == fmi2Status_fmi2Fatal {
                return Err(format!("call {k} ({call:?}): fmi2Fatal (a caught panic)"));
            }
            let logged = MESSAGES.with(|m| m.get()) > before;
            // (a NULL instance has no logger to report with)
            if s != fmi2Status_fmi2OK && !logged && !c.is_null() {
                return Err(format!("call {k} ({call:?}): status {s} without a log message"));
            }
        }
        if let Some(out) = finite_check {
            if let Some(i) = out.iter().position(|x| !x.is_finite()) {
                return Err(format!("call {k} ({call:?}): '{}' = {} with fmi2OK", d.table.get(reals[i]).unwrap().name, out[i]));
            }
        }
    }
    // SAFETY: freed once; NULL is a no-op.
    unsafe {
        api::free_fmu_state::<M>(c, &mut state);
        api::free_instance::<M>(c);
    }
    Ok(())
}

/// In the child: run one case (`FUZZ_CHILD=seed`, optional `FUZZ_KEEP` = the call indices
/// kept while shrinking), report on stdout, exit 0 when every rule held.
fn child(seed: u64) -> ! {
    let calls = case_calls(seed);
    let keep: Option<Vec<usize>> = std::env::var("FUZZ_KEEP").ok().map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect());
    let keep_fn = |k: usize| keep.as_ref().is_none_or(|v| v.contains(&k));
    let r = match seed % 3 {
        0 => run_calls::<PlantFmu>(&calls, &keep_fn),
        1 => run_calls::<ControllerFmu>(&calls, &keep_fn),
        _ => run_calls::<TrajectoryFmu>(&calls, &keep_fn),
    };
    match r {
        Ok(()) => std::process::exit(0),
        Err(e) => {
            if let Ok(path) = std::env::var("FUZZ_OUT") {
                let _ = std::fs::write(path, &e);
            }
            std::process::exit(3)
        }
    }
}

/// Runs one case in a child process; `Err` with what went wrong.
fn run_child(seed: u64, keep: Option<&[usize]>) -> Result<(), String> {
    let exe = std::env::current_exe().unwrap();
    let mut cmd = Command::new(exe);
    let out_file = std::env::temp_dir().join(format!("amfmu-fuzz-{}-{seed}.txt", std::process::id()));
    let _ = std::fs::remove_file(&out_file);
    cmd.args(["--exact", "fuzz_child", "--nocapture", "--test-threads", "1"])
        .env("FUZZ_CHILD", seed.to_string())
        .env("FUZZ_OUT", &out_file);
    if let Some(k) = keep {
        cmd.env("FUZZ_KEEP", k.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(","));
    }
    let mut ch = cmd.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    loop {
        if let Some(st) = ch.try_wait().unwrap() {
            let msg = std::fs::read_to_string(&out_file).unwrap_or_default();
            let _ = std::fs::remove_file(&out_file);
            return match st.code() {
                Some(0) => Ok(()),
                Some(3) => Err(msg),
                code => Err(format!("crash: exit {code:?} (a signal if None)")),
            };
        }
        if t0.elapsed() > CASE_LIMIT {
            let _ = ch.kill();
            return Err(format!("hang: the case ran past {CASE_LIMIT:?}"));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// The child's entry point (a no-op unless `FUZZ_CHILD` is set).
#[test]
fn fuzz_child() {
    if let Ok(s) = std::env::var("FUZZ_CHILD") {
        child(s.parse().unwrap());
    }
}

#[test]
fn random_call_sequences_break_no_rule() {
    if std::env::var("FUZZ_CHILD").is_ok() {
        return;
    }
    let cases: u64 = std::env::var("FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(200);
    let base: u64 = std::env::var("FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(0);
    let mut failures = Vec::new();
    let mut calls = 0usize;
    for seed in base..base + cases {
        calls += case_calls(seed).len();
        if let Err(e) = run_child(seed, None) {
            // shrink: drop calls one at a time while the case still fails
            let n = case_calls(seed).len();
            let mut keep: Vec<usize> = (0..n).collect();
            let mut i = 0;
            while i < keep.len() {
                let mut trial = keep.clone();
                trial.remove(i);
                if run_child(seed, Some(&trial)).is_err() {
                    keep = trial;
                } else {
                    i += 1;
                }
            }
            let minimal: Vec<Call> = keep.iter().map(|&k| case_calls(seed)[k]).collect();
            failures.push(format!("seed {seed}: {e}\n  minimal sequence ({} calls): {minimal:?}", minimal.len()));
        }
    }
    println!("fuzz: {cases} cases (seeds {base}..{}), {calls} calls, {} failures", base + cases, failures.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
