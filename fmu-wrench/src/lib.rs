//! `WrenchSource`: the external disturbance wrenches of a scenario as piecewise-constant
//! windows, no inputs. Window k acts on its target (0 = off, 1 = base, 2 = end-effector) with
//! a constant force and moment (world frame) while `start <= t < stop`; every output is the
//! sum over the windows active at the communication point t. A communication point within
//! `EDGE_TOLERANCE * max(1, |t|)` of an edge counts as on it, so that masters that accumulate
//! time in floating point (`t += h`, `k h`, integer nanoseconds) all see the same edges.
//!
//! The outputs are a function of the parameters and the time only: the model keeps no state
//! of its own (the FMI layer saves the values, outputs included, in FMU states).

use fmi_export::model_description::{variables, Description, Table, Var, Vr};
use fmi_export::{FmuModel, Logger, Reader, Values, Writer};

/// Number of wrench windows.
pub const WINDOWS: usize = 8;
/// Relative tolerance of the window edges: `t` within `EDGE_TOLERANCE * max(1, |t|)` of an
/// edge is on it.
pub const EDGE_TOLERANCE: f64 = 1e-9;
/// Bound on every force (N) and moment (N.m) component: the sum of all windows stays finite.
pub const WRENCH_MAX: f64 = 1e9;
use fmu_common::{PAYLOAD_MASS_MAX, PAYLOAD_OFFSET_MAX, TIME_BOUND};

/// Value references of one window's parameters (`force`, `moment`: first of three).
#[derive(Clone, Copy, Debug)]
pub struct WindowVrs {
    pub target: Vr,
    pub start: Vr,
    pub stop: Vr,
    pub force: Vr,
    pub moment: Vr,
}

impl WindowVrs {
    /// Adds `window{k}.target`, `.start`, `.stop`, `.force[1..3]`, `.moment[1..3]`.
    fn add(t: &mut Table, k: usize) -> WindowVrs {
        let name = |s: &str| format!("window{k}.{s}");
        let par = |s: &str, u: &str, d: &str| Var::real(&name(s)).parameter().unit(u).start(0.0).describe(&format!("Window {k}: {d}"));
        let wrench = |s: &str, u: &str, d: &str| par(s, u, d).min(-WRENCH_MAX).max(WRENCH_MAX);
        WindowVrs {
            target: t.add(
                Var::integer(&name("target"))
                    .parameter()
                    .min(0.0)
                    .max(2.0)
                    .start_int(0)
                    .describe(&format!("Window {k}: what its wrench acts on: 0 = off, 1 = base, 2 = end-effector")),
            ),
            start: t.add(par("start", "s", "time from which it is active (inclusive)").min(-TIME_BOUND).max(TIME_BOUND)),
            stop: t.add(par("stop", "s", "time from which it is no longer active (exclusive, >= start)").min(-TIME_BOUND).max(TIME_BOUND)),
            force: t.add_vector(wrench("force", "N", "force on the target while active, world frame"), &[0.0; 3]),
            moment: t.add_vector(wrench("moment", "N.m", "moment on the target while active, world frame"), &[0.0; 3]),
        }
    }
}

/// Number of payload event slots.
pub const PAYLOAD_EVENTS: usize = 8;

/// Value references of one payload event's parameters (`com`: first of three).
#[derive(Clone, Copy, Debug)]
pub struct PayloadVrs {
    pub time: Vr,
    pub mass: Vr,
    pub com: Vr,
}

impl PayloadVrs {
    /// Adds `payload{k}.time`, `.mass`, `.com[1..3]` (the plant's payload ranges).
    fn add(t: &mut Table, k: usize) -> PayloadVrs {
        let par = |s: &str, u: &str, d: &str| {
            Var::real(&format!("payload{k}.{s}")).parameter().unit(u).start(0.0).describe(&format!("Payload event {k}: {d}"))
        };
        PayloadVrs {
            time: t.add(par("time", "s", "from when it holds (events in time order)").min(-TIME_BOUND).max(TIME_BOUND)),
            mass: t.add(par("mass", "kg", "the payload's mass (0: released)").min(0.0).max(PAYLOAD_MASS_MAX)),
            com: t.add_vector(
                par("com", "m", "the payload's position in the end-effector frame").min(-PAYLOAD_OFFSET_MAX).max(PAYLOAD_OFFSET_MAX),
                &[0.0; 3],
            ),
        }
    }
}

variables! {
    /// Value references, in declaration order.
    pub struct Vrs in t {
        let out = |n: &str, u: &str, d: &str| Var::real(n).output().unit(u).describe(d);
        // the plant's input names, so that an SSP connects them by name
        pub base_force: Vr = t.add_vector(out("base.force", "N", "External force at the base origin, world frame: sum of the active windows on the base"), &[0.0; 3]);
        pub base_moment: Vr = t.add_vector(out("base.moment", "N.m", "External moment on the base, world frame: sum of the active windows on the base"), &[0.0; 3]);
        pub ee_force: Vr = t.add_vector(out("ee.force", "N", "External force at the end-effector point, world frame: sum of the active windows on the end-effector"), &[0.0; 3]);
        pub ee_moment: Vr = t.add_vector(out("ee.moment", "N.m", "External moment on the end-effector, world frame: sum of the active windows on the end-effector"), &[0.0; 3]);
        pub active: Vr = t.add(Var::integer("active").output().describe("Number of windows active at the current communication point"));
        pub windows: [WindowVrs; WINDOWS] = std::array::from_fn(|k| WindowVrs::add(&mut t, k + 1));
        // the plant's payload input names
        pub payload_mass: Vr = t.add(out("payload.mass", "kg", "Mass of the payload held at the end-effector: that of the latest payload event (0 before the first)"));
        pub payload_com: Vr = t.add_vector(out("payload.com", "m", "The payload's position in the end-effector frame: that of the latest payload event"), &[0.0; 3]);
        pub payload_count: Vr = t.add(
            Var::integer("payloads.count").parameter().min(0.0).max(PAYLOAD_EVENTS as f64).start_int(0).describe(
                "How many payload events (payload1..payloadN) are in use: from each one's time the payload is its mass and position (a pick; mass 0: a release)",
            ),
        );
        pub payloads: [PayloadVrs; PAYLOAD_EVENTS] = std::array::from_fn(|k| PayloadVrs::add(&mut t, k + 1));
    }
}

fmi_export::described!(Vrs, identifier: "WrenchSource", description: "Piecewise-constant external wrench windows on the base and the end-effector", stop: 10.0, step: 1e-3);

/// The model: stateless, the outputs follow from the parameters and the time.
#[derive(Clone, Copy, Debug, Default)]
pub struct WrenchSource;

const TARGETS: [&str; 3] = ["off", "base", "ee"];

/// Writes every output for the communication point `t`.
fn write_outputs(v: &mut Values, t: f64) {
    let r = vrs();
    let eps = EDGE_TOLERANCE * t.abs().max(1.0);
    let mut sum = [[0.0; 6]; 2]; // [base, ee] x [force, moment]
    let mut active = 0;
    for w in &r.windows {
        let s = match v.integer[w.target] {
            1 => &mut sum[0],
            2 => &mut sum[1],
            _ => continue,
        };
        // start <= t < stop, with t within eps of an edge taken as on it
        if !(t >= v.real[w.start] - eps && t < v.real[w.stop] - eps) {
            continue;
        }
        let (f, m) = (v.array::<3>(w.force), v.array::<3>(w.moment));
        for k in 0..3 {
            s[k] += f[k];
            s[3 + k] += m[k];
        }
        active += 1;
    }
    v.set_reals(r.base_force, &sum[0][..3]);
    v.set_reals(r.base_moment, &sum[0][3..]);
    v.set_reals(r.ee_force, &sum[1][..3]);
    v.set_reals(r.ee_moment, &sum[1][3..]);
    v.integer[r.active] = active;
    // the latest payload event at t (within eps of its time: on it)
    let n = v.integer[r.payload_count].clamp(0, PAYLOAD_EVENTS as i32) as usize;
    let latest = r.payloads[..n].iter().rev().find(|e| t >= v.real[e.time] - eps);
    let (mass, com) = latest.map_or((0.0, [0.0; 3]), |e| (v.real[e.mass], v.array::<3>(e.com)));
    v.real[r.payload_mass] = mass;
    v.set_reals(r.payload_com, &com);
}

impl FmuModel for WrenchSource {
    fn description() -> &'static Description {
        description()
    }

    fn new(_ctx: &fmi_export::Context) -> Result<Self, String> {
        Ok(WrenchSource)
    }

    fn exit_initialization(&mut self, v: &mut Values, t0: f64, log: &Logger) -> Result<(), String> {
        let mut enabled = 0;
        for (k, w) in vrs().windows.iter().enumerate().map(|(k, w)| (k + 1, w)) {
            let target = v.integer[w.target];
            if target == 0 {
                continue;
            }
            let (start, stop) = (v.real[w.start], v.real[w.stop]);
            for (what, x) in [("start", start), ("stop", stop)] {
                if !x.is_finite() {
                    return Err(format!("window{k}.{what} = {x} is not finite"));
                }
            }
            if stop < start {
                return Err(format!("window{k}.stop = {stop} is before window{k}.start = {start}"));
            }
            let target = TARGETS.get(target as usize).ok_or_else(|| format!("window{k}.target = {target} is not 0, 1 or 2"))?;
            log.info(&format!(
                "window{k}: {target}, [{start}, {stop}) s, force {:?} N, moment {:?} N.m",
                v.array::<3>(w.force),
                v.array::<3>(w.moment)
            ));
            enabled += 1;
        }
        if enabled == 0 {
            log.info("no window enabled: every wrench output is 0");
        }
        let r = vrs();
        let n = v.integer[r.payload_count] as usize;
        for k in 0..n {
            let e = &r.payloads[k];
            let com = v.array::<3>(e.com);
            let d = (com[0] * com[0] + com[1] * com[1] + com[2] * com[2]).sqrt();
            if d > PAYLOAD_OFFSET_MAX {
                return Err(format!("payload{}.com is {d:.4} m from the end-effector point, more than {PAYLOAD_OFFSET_MAX} m", k + 1));
            }
            if k > 0 && v.real[e.time] < v.real[r.payloads[k - 1].time] {
                return Err(format!(
                    "payload{}.time = {} is before payload{}.time = {} (events in time order)",
                    k + 1,
                    v.real[e.time],
                    k,
                    v.real[r.payloads[k - 1].time]
                ));
            }
            log.info(&format!("payload{}: from {} s, {} kg at {com:?} m (end-effector frame)", k + 1, v.real[e.time], v.real[e.mass]));
        }
        write_outputs(v, t0);
        Ok(())
    }

    fn update_outputs(&mut self, v: &mut Values, t: f64, _inputs_time: f64, _initialized: bool, _log: &Logger) -> Result<(), String> {
        // in initialization mode too: from the parameters as they are now, at the start time
        write_outputs(v, t);
        Ok(())
    }

    fn do_step(&mut self, v: &mut Values, t: f64, h: f64, _log: &Logger) -> Result<(), String> {
        write_outputs(v, t + h);
        Ok(())
    }

    fn save(&self, _w: &mut Writer) {}

    fn load(&mut self, _v: &Values, _r: &mut Reader, _initialized: bool) -> Result<(), String> {
        Ok(())
    }
}

fmi_export::export_fmu!(WrenchSource);
