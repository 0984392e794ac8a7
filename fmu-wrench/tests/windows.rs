//! WrenchSource through the FMI 2.0 entry points (the functions the C export forwards to,
//! with an importer's logger): the window edges at the communication points of three
//! masters' time bases against exact rational times, overlapping and disabled windows, the
//! parameter check, FMU states and the outputs in initialization mode.

use fmi_export::fmi_sys::fmi2::*;
use fmi_export::{api, FmuModel};
use fmu_wrench::{vrs, WrenchSource, WINDOWS};
use std::cell::RefCell;
use std::ffi::{c_char, c_void, CStr, CString};

type M = WrenchSource;
const OK: fmi2Status = fmi2Status_fmi2OK;
const ERROR: fmi2Status = fmi2Status_fmi2Error;

thread_local! {
    static LOG: RefCell<Vec<(fmi2Status, String)>> = const { RefCell::new(Vec::new()) };
}

/// The layer logs with format "%s" and the message as the one variadic argument, which the
/// x86-64 and AArch64 calling conventions pass like a sixth fixed one.
unsafe extern "C" fn logger(
    _env: *mut c_void,
    _name: *const c_char,
    status: fmi2Status,
    _cat: *const c_char,
    _fmt: *const c_char,
    msg: *const c_char,
) {
    let m = CStr::from_ptr(msg).to_string_lossy().into_owned();
    LOG.with(|l| l.borrow_mut().push((status, m)));
}

fn log_with(status: fmi2Status) -> Vec<String> {
    LOG.with(|l| l.borrow().iter().filter(|(s, _)| *s == status).map(|(_, m)| m.clone()).collect())
}

/// Every output: `base.force`, `base.moment`, `ee.force`, `ee.moment` (12 Reals), `active`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Outputs {
    wrench: [f64; 12],
    active: i32,
}

/// One window's parameters.
#[derive(Clone, Copy, Debug)]
struct Window {
    target: i32,
    start: f64,
    stop: f64,
    force: [f64; 3],
    moment: [f64; 3],
}

fn window(target: i32, start: f64, stop: f64, force: [f64; 3], moment: [f64; 3]) -> Window {
    Window { target, start, stop, force, moment }
}

/// An instance made by fmi2Instantiate with a logger, freed on drop.
struct Fmu(fmi2Component);

impl Fmu {
    /// Instantiated, set up at `t0`, in initialization mode, with `windows` as windows 1, 2...
    fn init(t0: f64, windows: &[Window]) -> Fmu {
        let cb = fmi_export::importer_callbacks(logger);
        let (name, guid) = (CString::new("wrench").unwrap(), CString::new(M::description().guid.clone()).unwrap());
        // SAFETY: FMI 2.0 arguments; the logger is called only during the calls below and the
        // layer copies the callback pointer.
        let c = unsafe { api::instantiate::<M>(name.as_ptr(), fmi2Type_fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), &cb, 0, 1) };
        assert!(!c.is_null());
        let f = Fmu(c);
        // SAFETY: a live instance.
        unsafe {
            assert_eq!(api::setup_experiment::<M>(c, 0, 0.0, t0, 0, 0.0), OK);
            assert_eq!(api::enter_initialization_mode::<M>(c), OK);
        }
        for (k, w) in windows.iter().enumerate() {
            f.set_window(k, w);
        }
        f
    }

    /// Sets window `k` (0-based) through fmi2SetInteger/fmi2SetReal.
    fn set_window(&self, k: usize, w: &Window) {
        let v = &vrs().windows[k];
        let reals = [w.start, w.stop, w.force[0], w.force[1], w.force[2], w.moment[0], w.moment[1], w.moment[2]];
        let rvr = [v.start, v.stop, v.force, v.force + 1, v.force + 2, v.moment, v.moment + 1, v.moment + 2];
        // SAFETY: a live instance; the arrays outlive the calls.
        unsafe {
            assert_eq!(api::set_integer::<M>(self.0, &v.target, 1, &w.target), OK);
            assert_eq!(api::set_real::<M>(self.0, rvr.as_ptr(), rvr.len(), reals.as_ptr()), OK);
        }
    }

    fn exit(&self) -> fmi2Status {
        // SAFETY: a live instance.
        unsafe { api::exit_initialization_mode::<M>(self.0) }
    }

    fn step(&self, t: f64, h: f64) {
        // SAFETY: a live instance.
        unsafe { assert_eq!(api::do_step::<M>(self.0, t, h, 1), OK, "step from {t} by {h}") };
    }

    fn outputs(&self) -> Outputs {
        let r = vrs();
        let vr: Vec<u32> = (r.base_force..r.base_force + 12).collect();
        let mut o = Outputs { wrench: [0.0; 12], active: -1 };
        // SAFETY: a live instance; the buffers have the lengths passed.
        unsafe {
            assert_eq!(api::get_real::<M>(self.0, vr.as_ptr(), 12, o.wrench.as_mut_ptr()), OK);
            assert_eq!(api::get_integer::<M>(self.0, &r.active, 1, &mut o.active), OK);
        }
        o
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: made by fmi2Instantiate, freed once.
        unsafe { api::free_instance::<M>(self.0) }
    }
}

/// The expected outputs when the windows `active` (indices into `windows`) are active.
fn expected(windows: &[Window], active: impl Fn(usize) -> bool) -> Outputs {
    let mut o = Outputs { wrench: [0.0; 12], active: 0 };
    for (_, w) in windows.iter().enumerate().filter(|&(k, w)| w.target != 0 && active(k)) {
        let off = if w.target == 1 { 0 } else { 6 };
        for i in 0..3 {
            o.wrench[off + i] += w.force[i];
            o.wrench[off + 3 + i] += w.moment[i];
        }
        o.active += 1;
    }
    o
}

const H: f64 = 1e-3;
const N: u64 = 10_000; // 0 to 10 s

/// [4, 5) s on the base and [9, 10) s on the end-effector, h = 1 ms: the window edges are
/// communication points, k/1000 with k integer.
fn scenario() -> [Window; 2] {
    [window(1, 4.0, 5.0, [1.5, -2.0, 30.0], [0.25, 0.0, -4.0]), window(2, 9.0, 10.0, [15.0, -10.0, 0.0], [0.0, 2.5, 0.125])]
}

/// The reference at communication point k (t = k/1000 exactly): window j is active when
/// 1000 start_j <= k < 1000 stop_j, in integers.
fn reference(windows: &[Window], k: u64) -> Outputs {
    expected(windows, |j| (windows[j].start * 1000.0) as u64 <= k && k < (windows[j].stop * 1000.0) as u64)
}

/// A master's time base: the communication point k and the step from it.
type Master = fn(u64) -> (f64, f64);

/// FMPy: every point rounded from k h, the step the difference of two points.
fn fmpy(k: u64) -> (f64, f64) {
    let (t, next) = (k as f64 * H, (k + 1) as f64 * H);
    (t, next - t)
}

/// libcosim: integer nanoseconds, converted to seconds.
fn nanoseconds(k: u64) -> (f64, f64) {
    let ns = 1_000_000;
    ((k * ns) as f64 * 1e-9, ns as f64 * 1e-9)
}

/// Runs from 0 to N h, comparing the outputs at every communication point with the exact
/// reference; `times` gives the master's (t, h) at point k, or `None`: t += h.
fn run_against_reference(windows: &[Window], times: Option<Master>) -> Vec<f64> {
    let f = Fmu::init(0.0, windows);
    assert_eq!(f.outputs(), reference(windows, 0), "in initialization mode");
    assert_eq!(f.exit(), OK);
    let mut t = 0.0;
    let mut points = vec![t];
    for k in 0..N {
        let (tc, h) = times.map_or((t, H), |m| m(k));
        f.step(tc, h);
        t = tc + h;
        points.push(t);
        assert_eq!(f.outputs(), reference(windows, k + 1), "at communication point {} (t = {t:?})", k + 1);
    }
    points
}

#[test]
fn edges_at_every_communication_point_match_exact_rational_times() {
    let w = scenario();
    for master in [fmpy as Master, nanoseconds] {
        run_against_reference(&w, Some(master));
    }
}

#[test]
fn an_accumulated_time_master_gets_the_same_edges() {
    let w = scenario();
    let t = run_against_reference(&w, None);
    // the case it is about: t += h drifts off the edges (t_4000 < 4, t_10000 < 10)
    assert!(t[4000] < 4.0 && t[5000] > 5.0 && t[9000] > 9.0 && t[10_000] < 10.0, "{:?}", [t[4000], t[5000], t[9000], t[10_000]]);
}

#[test]
fn overlapping_windows_on_the_same_target_add() {
    let w = [
        window(1, 1.0, 3.0, [1.0, 2.0, 3.0], [0.5, 0.0, 0.0]),
        window(1, 2.0, 4.0, [10.0, 20.0, 30.0], [0.0, -1.0, 0.0]),
        window(2, 2.5, 3.0, [0.0, 0.0, -7.0], [0.0, 0.0, 9.0]),
        window(1, 2.5, 3.5, [100.0, 0.0, 0.0], [0.0, 0.0, 5.0]),
    ];
    let f = Fmu::init(0.0, &w);
    assert_eq!(f.exit(), OK);
    // h = 0.1, accumulated: the points near 1, 2, 2.5, 3, 3.5 and 4 are off by rounding
    let mut t = 0.0;
    for k in 1..=50 {
        f.step(t, 0.1);
        t += 0.1;
        let on = |j: usize| (w[j].start * 10.0) as i32 <= k && k < (w[j].stop * 10.0) as i32;
        let o = f.outputs();
        assert_eq!(o, expected(&w, on), "t = {t:?}");
        if k == 25 {
            // windows 1, 2 and 4 on the base, 3 on the end-effector
            assert_eq!(o.active, 4);
            assert_eq!(o.wrench[..6], [111.0, 22.0, 33.0, 0.5, -1.0, 5.0]);
            assert_eq!(o.wrench[6..], [0.0, 0.0, -7.0, 0.0, 0.0, 9.0]);
        }
    }
}

#[test]
fn a_window_with_target_off_has_no_effect() {
    let w = scenario();
    // every other window off, with large wrenches and (not checked, being off) stop < start
    let mut all = [window(0, 3.0, 8.0, [1e9; 3], [-1e9; 3]); WINDOWS];
    all[1] = w[0];
    all[2] = window(0, 5.0, 1.0, [7.0; 3], [7.0; 3]);
    all[5] = w[1];
    let f = Fmu::init(0.0, &all);
    assert_eq!(f.exit(), OK);
    let mut t = 0.0;
    for k in 0..N {
        f.step(t, H);
        t += H;
        assert_eq!(f.outputs(), reference(&w, k + 1), "t = {t:?}");
    }
}

#[test]
fn an_invalid_window_is_refused_naming_the_variable() {
    let mut w = [window(0, 0.0, 0.0, [0.0; 3], [0.0; 3]); 3];
    w[0] = window(1, 0.0, 1.0, [1.0; 3], [0.0; 3]);
    w[2] = window(2, 2.0, 1.0, [1.0; 3], [0.0; 3]);
    let f = Fmu::init(0.0, &w);
    assert_eq!(f.exit(), ERROR);
    let e = log_with(ERROR);
    assert_eq!(e.last().unwrap(), "fmi2ExitInitializationMode: window3.stop = 1 is before window3.start = 2");
    // a zero-length window is valid (and never active)
    let z = Fmu::init(0.0, &[window(2, 1.0, 1.0, [1.0; 3], [0.0; 3])]);
    assert_eq!(z.exit(), OK);
    z.step(0.0, 1.0);
    assert_eq!(z.outputs(), expected(&[], |_| false));
    // bounds, when set: a target other than 0, 1, 2, a wrench beyond 1e9, a non-finite time
    let g = Fmu::init(0.0, &[]);
    let v = &vrs().windows[4];
    // SAFETY: a live instance; the values outlive the calls.
    unsafe {
        assert_eq!(api::set_integer::<M>(g.0, &v.target, 1, &3), ERROR);
        assert!(log_with(ERROR).last().unwrap().contains("'window5.target'"));
        assert_eq!(api::reset::<M>(g.0), OK);
        assert_eq!(api::set_real::<M>(g.0, &(v.moment + 2), 1, &2e9), ERROR);
        assert!(log_with(ERROR).last().unwrap().contains("'window5.moment[3]' is outside [-1000000000, 1000000000]"));
        assert_eq!(api::reset::<M>(g.0), OK);
        assert_eq!(api::set_real::<M>(g.0, &v.stop, 1, &f64::INFINITY), ERROR);
        assert!(log_with(ERROR).last().unwrap().contains("'window5.stop' is not finite"));
    }
}

#[test]
fn fmu_state_saved_mid_window_reproduces_the_outputs() {
    // t += h, saved at 4.5 s (inside the base window), run on past both window ends
    let w = scenario();
    let f = Fmu::init(0.0, &w);
    assert_eq!(f.exit(), OK);
    let mut t0 = 0.0;
    for _ in 0..4500 {
        f.step(t0, H);
        t0 += H;
    }
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    // SAFETY: a live instance; `state` is made and freed by it.
    unsafe { assert_eq!(api::get_fmu_state::<M>(f.0, &mut state), OK) };
    let run = |f: &Fmu| -> Vec<Outputs> {
        let mut t = t0;
        (4500..N)
            .map(|_| {
                f.step(t, H);
                t += H;
                f.outputs()
            })
            .collect()
    };
    let first = run(&f);
    assert_eq!(first, (4501..=N).map(|k| reference(&w, k)).collect::<Vec<_>>());
    // the same instance, restored
    // SAFETY: as above.
    unsafe { assert_eq!(api::set_fmu_state::<M>(f.0, state), OK) };
    assert_eq!(f.outputs(), reference(&w, 4500), "right after fmi2SetFMUstate");
    assert_eq!(run(&f), first);
    // serialized, into a fresh instance that never saw the parameters
    let g = Fmu::init(0.0, &[]);
    assert_eq!(g.exit(), OK);
    // SAFETY: live instances; the buffer has the size asked for.
    unsafe {
        let mut size = 0;
        assert_eq!(api::serialized_fmu_state_size::<M>(f.0, state, &mut size), OK);
        let mut buf = vec![0u8; size];
        assert_eq!(api::serialize_fmu_state::<M>(f.0, state, buf.as_mut_ptr() as *mut fmi2Byte, size), OK);
        let mut copy: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(api::deserialize_fmu_state::<M>(g.0, buf.as_ptr() as *const fmi2Byte, size, &mut copy), OK);
        assert_eq!(api::set_fmu_state::<M>(g.0, copy), OK);
        assert_eq!(api::free_fmu_state::<M>(g.0, &mut copy), OK);
        assert_eq!(api::free_fmu_state::<M>(f.0, &mut state), OK);
    }
    assert_eq!(g.outputs(), reference(&w, 4500));
    assert_eq!(run(&g), first);
}

#[test]
fn outputs_are_correct_in_initialization_mode() {
    // the start time just below 4 (accumulated in floating point): on the edge
    let t0 = 3.9999999999999996;
    let w = [window(1, 4.0, 5.0, [1.0, 2.0, 3.0], [4.0, 5.0, 6.0]), window(2, 3.0, 4.0, [9.0; 3], [9.0; 3])];
    let f = Fmu::init(t0, &w);
    let want = expected(&w, |j| j == 0);
    assert_eq!(f.outputs(), want);
    // a parameter set in initialization mode is seen at the next read
    f.set_window(1, &window(2, 3.0, 4.5, [9.0; 3], [9.0; 3]));
    let w2 = [w[0], window(2, 3.0, 4.5, [9.0; 3], [9.0; 3])];
    assert_eq!(f.outputs(), expected(&w2, |_| true));
    f.set_window(0, &window(0, 4.0, 5.0, [1.0, 2.0, 3.0], [4.0, 5.0, 6.0]));
    assert_eq!(f.outputs().active, 1);
    // and after initialization, the same at the start time
    assert_eq!(f.exit(), OK);
    assert_eq!(f.outputs().active, 1);
    assert!(
        log_with(OK).iter().any(|m| m == "window2: ee, [3, 4.5) s, force [9.0, 9.0, 9.0] N, moment [9.0, 9.0, 9.0] N.m"),
        "{:?}",
        log_with(OK)
    );
    // a window ending at the start time is not active there, one starting there is
    let g = Fmu::init(2.0, &[window(1, 1.0, 2.0 - 1e-10, [1.0; 3], [0.0; 3]), window(2, 2.0 + 1e-10, 3.0, [2.0; 3], [0.0; 3])]);
    assert_eq!(g.outputs(), expected(&[window(2, 0.0, 0.0, [2.0; 3], [0.0; 3])], |_| true));
}
