//! The three master protocols of the harness (`tools/amfmu/cosim.py`: feedthrough, gs,
//! jacobi), call for call: the same fmi2 calls in the same order with the same values, so
//! that a run gives the FMPy harness's trajectory bit for bit. What cosim.py computes about
//! the system is computed here the same way from the SSD and the modelDescriptions (connected
//! inputs and outputs, feedthrough components from ModelStructure and their dependency order,
//! the outputs that depend on inputs); what it adds as the harness, the row layout of its time
//! series and its reference, comes in a [`Plan`]:
//!
//! - `columns`: what each column of a row holds, as cosim.py's `SOURCES` names it: `("t", _)`,
//!   an output of a component (`("plant", "ee.position[1]")`: as the master transfers it at
//!   t; an output of a non-feedthrough component that depends on its inputs is read after the
//!   inputs of the step from t are set, at once by the feedthrough master, after the step by
//!   the conforming ones, and for the last row those step once more, unrecorded), an input of
//!   a component as set for the step from t (`("plant.input", "base.force[1]")`, its start
//!   value when no connection feeds it), the reference (`("x_ed", "x_ed[k]")`) and the error
//!   against it (`("ee_err", "ee_err[k]")`);
//! - `extra_reads`: outputs read with a component's outputs but not logged;
//! - `reference`: the outputs compared with a reference trajectory (one row per communication
//!   point), and the error norm above which the run stops as diverged;
//! - `law_time`: the output whose offset from t is reported (max |lawTime − t|);
//! - `joint_flags`: Boolean outputs sampled after every step of their component, reported as
//!   the first time each was true;
//! - `init_reads` (Reals read in initialization mode, after the parameters: the controller's
//!   limits), `final_reads` (after the loop: how the controller read the master);
//! - `lag`: the harness's first-order lag on some inputs of a component (`[lag] where =
//!   "harness"`; its coefficients `a`, `beta` computed by the harness).
//!
//! The loop allocates nothing: every buffer is sized before it starts, and messages are only
//! formatted when a run stops.

use crate::system::{status, Kind, System, LABELS};
use fmi::fmi2::instance::{CoSimulation, Common};
use fmi::fmi2::schema::Causality;
use fmi::fmi2::{Fmi2Error, Fmi2Res};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// A master protocol (cosim.py's MASTERS).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Master {
    /// Each component's outputs read after the inputs they depend on are set, then every FMU steps.
    Feedthrough,
    /// FMI 2.0 §4.2.4-conforming Gauss-Seidel: the feedthrough components step and are read
    /// first, then the others get their outputs, step and are read.
    Gs,
    /// Every FMU steps, then all connections are exchanged.
    Jacobi,
}

impl Master {
    pub const ALL: [Master; 3] = [Master::Feedthrough, Master::Gs, Master::Jacobi];

    pub fn name(self) -> &'static str {
        match self {
            Master::Feedthrough => "feedthrough",
            Master::Gs => "gs",
            Master::Jacobi => "jacobi",
        }
    }

    pub fn parse(s: &str) -> Result<Master, String> {
        Master::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| format!("unknown master '{s}' (one of feedthrough, gs, jacobi)"))
    }
}

/// A reference trajectory the outputs `outputs` of `component` are compared with.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    pub component: String,
    pub outputs: Vec<String>,
    /// Little-endian f64, one row of `outputs.len()` values per communication point
    /// (`values` instead, when given in memory).
    #[serde(default)]
    pub file: Option<PathBuf>,
    #[serde(default)]
    pub values: Vec<f64>,
    /// The run stops as diverged when the error's norm exceeds this.
    pub limit: f64,
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFlags {
    pub component: String,
    /// Boolean outputs.
    pub names: Vec<String>,
    /// How the result names each (default: the names).
    #[serde(default)]
    pub labels: Vec<String>,
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinalReads {
    pub component: String,
    #[serde(default)]
    pub reals: Vec<String>,
    #[serde(default)]
    pub booleans: Vec<String>,
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lag {
    pub component: String,
    pub inputs: Vec<String>,
    /// y ← u + (y − u)·a; the input set is the step mean u + (y − u)·beta.
    pub a: f64,
    pub beta: f64,
}

/// What the harness adds to the SSP system (see the module's description).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    pub columns: Vec<(String, String)>,
    #[serde(default)]
    pub extra_reads: Vec<(String, Vec<String>)>,
    #[serde(default)]
    pub reference: Option<Reference>,
    #[serde(default)]
    pub law_time: Option<(String, String)>,
    #[serde(default)]
    pub joint_flags: Option<JointFlags>,
    #[serde(default)]
    pub init_reads: Vec<(String, Vec<String>)>,
    #[serde(default)]
    pub final_reads: Option<FinalReads>,
    #[serde(default)]
    pub lag: Option<Lag>,
    /// The communication points (little-endian f64, at least n + 2: one past the last row) and
    /// the step sizes (at least n + 1), when the master keeps time otherwise than t0 + k·h and
    /// h (cosim.py's clocks: integer nanoseconds, a running sum).
    #[serde(default)]
    pub times: Option<PathBuf>,
    #[serde(default)]
    pub steps: Option<PathBuf>,
}

impl Plan {
    /// The plan of a run without the harness: the time and every output connector of every
    /// component (connected or only observed), in SSD order.
    pub fn connectors(system: &System) -> Plan {
        let mut columns = vec![("t".to_string(), "t".to_string())];
        for c in &system.structure.components {
            for k in c.connectors.iter().filter(|k| k.kind == "output") {
                columns.push((c.name.clone(), k.name.clone()));
            }
        }
        Plan { columns, ..Plan::default() }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct Options {
    pub master: Master,
    /// Overrides the SSD's stop time.
    pub t_end: Option<f64>,
    /// Any status other than fmi2OK stops the run (PyFMI's behaviour).
    pub strict: bool,
    /// Time every fmi2 call (`Outcome::time_in_fmus`), as the harness does.
    pub time_fmus: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options { master: Master::Feedthrough, t_end: None, strict: false, time_fmus: true }
    }
}

/// One run.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    pub master: Master,
    /// The columns' names: `t`, `x_ed[k]`, `ee_err[k]`, `<component>.<output>`, `<component>.input.<input>`.
    pub columns: Vec<String>,
    pub rows: usize,
    /// rows × columns, row-major.
    #[serde(skip)]
    pub data: Vec<f64>,
    pub diverged: bool,
    /// Why the run stopped early ("" when it ran to the end).
    pub reason: String,
    /// s, the loop (after initialization).
    pub wall_time: f64,
    /// s of CPU time of the loop's thread (the wall time less the time other processes had
    /// the core).
    pub cpu_time: f64,
    /// s of fmi2 get/set/doStep calls (0 unless timed).
    pub time_in_fmus: f64,
    /// Communication steps done (fmi2DoStep rounds).
    pub steps: usize,
    pub start_time: f64,
    pub step: f64,
    /// Each component's warnings.
    pub warnings: Vec<(String, Vec<String>)>,
    pub init_reads: Vec<Vec<f64>>,
    pub final_reals: Option<Vec<f64>>,
    pub final_booleans: Option<Vec<bool>>,
    pub law_time_offset: f64,
    /// (label, the communication point at which the flag was first seen true), in the order found.
    pub joint_limits: Vec<(String, f64)>,
}

/// Where a column's value comes from.
#[derive(Clone, Copy, Debug)]
enum Src {
    T,
    Reference(usize),
    Error(usize),
    Out(usize, usize),
    Dep(usize, usize),
    In(usize, usize),
    Const(f64),
}

struct LagState {
    idx: Vec<usize>,
    a: f64,
    beta: f64,
    y: Vec<f64>,
    started: bool,
}

/// One component in the master: what is read from it and set into it, and where its inputs
/// come from (cosim.py's `_Component`).
struct Comp {
    feedthrough: bool,
    out_names: Vec<String>,
    dep_names: Vec<String>,
    in_names: Vec<String>,
    out_vr: Vec<u32>,
    out: Vec<f64>,
    dep_vr: Vec<u32>,
    dep: Vec<f64>,
    in_vr: Vec<u32>,
    in_buf: Vec<f64>,
    /// (source component, input indices, its output indices)
    sources: Vec<(usize, Vec<usize>, Vec<usize>)>,
    linear: Option<(Vec<f64>, Vec<f64>)>,
    lag: Option<LagState>,
}

struct Joint {
    comp: usize,
    vrs: Vec<u32>,
    labels: Vec<String>,
    flags: Vec<i32>,
    last: Vec<i32>,
    first: Vec<(String, f64)>,
}

struct Run<'s> {
    sys: &'s mut System,
    comps: Vec<Comp>,
    error_from: u8,
    time_fmus: bool,
    fmu_time: Duration,
    joint: Option<Joint>,
}

fn fmt_g3(x: f64) -> String {
    // Python's format(x, ".3g")
    if !x.is_finite() {
        return if x.is_nan() {
            "nan".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    let e = format!("{x:.2e}");
    let (mantissa, exp) = e.split_once('e').expect("exponent");
    let exp: i32 = exp.parse().expect("exponent");
    let strip = |s: &str| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s.to_string()
        }
    };
    if (-4..3).contains(&exp) {
        strip(&format!("{x:.*}", (2 - exp) as usize))
    } else {
        format!("{}e{}{:02}", strip(mantissa), if exp < 0 { '-' } else { '+' }, exp.abs())
    }
}

impl Run<'_> {
    #[inline]
    fn timed<R>(&mut self, f: impl FnOnce(&mut System) -> R) -> R {
        if self.time_fmus {
            let t0 = Instant::now();
            let r = f(self.sys);
            self.fmu_time += t0.elapsed();
            r
        } else {
            f(self.sys)
        }
    }

    /// The harness's status check (`Fmu._check`): a status at or above `error_from` is an
    /// error naming the FMU, the call and the last message.
    #[cold]
    fn failure(&mut self, c: usize, st: u8, what: &dyn Fn() -> String) -> String {
        self.sys.collect_log();
        let comp = &self.sys.components[c];
        let msg = if st > 1 { comp.last_error() } else { comp.warnings().pop().unwrap_or_else(|| "(no message)".into()) };
        let label = LABELS.get(st as usize).copied().unwrap_or("?");
        format!("{}: {} returned {label}: {msg}", comp.fmu, what())
    }

    #[inline]
    fn check(&mut self, c: usize, r: Result<Fmi2Res, Fmi2Error>, what: &dyn Fn() -> String) -> Result<(), String> {
        let st = status(&r);
        if st >= self.error_from {
            return Err(self.failure(c, st, what));
        }
        Ok(())
    }

    fn get_out(&mut self, c: usize) -> Result<(), String> {
        self.get_reals(c, false)
    }

    fn get_dep(&mut self, c: usize) -> Result<(), String> {
        self.get_reals(c, true)
    }

    /// fmi2GetReal of component `c`'s input-independent outputs (`out`) or, with `dep`, of its
    /// input-dependent ones (`dep`), into their buffers.
    fn get_reals(&mut self, c: usize, dep: bool) -> Result<(), String> {
        let k = &mut self.comps[c];
        let (vals, vrs) = if dep { (&mut k.dep, &mut k.dep_vr) } else { (&mut k.out, &mut k.out_vr) };
        let (mut vals, vrs) = (std::mem::take(vals), std::mem::take(vrs));
        let r = self.timed(|s| s.components[c].instance.get_real(&vrs, &mut vals));
        let k = &mut self.comps[c];
        if dep {
            (k.dep, k.dep_vr) = (vals, vrs);
        } else {
            (k.out, k.out_vr) = (vals, vrs);
        }
        self.check(c, r, &|| "fmi2GetReal".into())
    }

    fn set_in(&mut self, c: usize) -> Result<(), String> {
        let buf = std::mem::take(&mut self.comps[c].in_buf);
        let vr = std::mem::take(&mut self.comps[c].in_vr);
        let r = self.timed(|s| s.components[c].instance.set_real(&vr, &buf));
        self.comps[c].in_buf = buf;
        self.comps[c].in_vr = vr;
        self.check(c, r, &|| "fmi2SetReal".into())
    }

    fn do_step(&mut self, c: usize, t: f64, h: f64) -> Result<(), String> {
        let r = self.timed(|s| s.components[c].instance.do_step(t, h, true));
        self.check(c, r, &|| format!("fmi2DoStep at t = {t:.3} s"))
    }

    /// Its input values from the sources' latest outputs; the harness's lag, if any,
    /// advances one step (cosim.py's `_Component.inputs`).
    fn inputs(&mut self, c: usize) {
        let mut v = std::mem::take(&mut self.comps[c].in_buf);
        for (src, di, si) in &self.comps[c].sources {
            let out = &self.comps[*src].out;
            for (d, s) in di.iter().zip(si) {
                v[*d] = out[*s];
            }
        }
        let comp = &mut self.comps[c];
        if let Some((f, o)) = &comp.linear {
            for (x, f) in v.iter_mut().zip(f) {
                *x *= f;
            }
            for (x, o) in v.iter_mut().zip(o) {
                *x += o;
            }
        }
        if let Some(lag) = &mut comp.lag {
            if !lag.started {
                for (y, i) in lag.y.iter_mut().zip(&lag.idx) {
                    *y = v[*i]; // start at the first command (trimmed actuators)
                }
                lag.started = true;
            }
            for (y, i) in lag.y.iter_mut().zip(&lag.idx) {
                let u = v[*i];
                let mean = u + (*y - u) * lag.beta;
                *y = u + (*y - u) * lag.a;
                v[*i] = mean;
            }
        }
        comp.in_buf = v;
    }

    /// One step of component `c` from communication point k; its joint flags are then
    /// sampled (also when the step failed).
    fn step(&mut self, c: usize, k: usize, clock: &Clock) -> Result<(), String> {
        let r = self.do_step(c, clock.times[k], clock.steps[k]);
        if self.joint.as_ref().is_some_and(|j| j.comp == c) {
            self.sample_joint_limits(clock.times[k + 1]);
        }
        r
    }

    /// The joint flags at communication point t: the first time each is true (looked at only
    /// when a flag changed); an instance in the error state is not asked again.
    fn sample_joint_limits(&mut self, t: f64) {
        let Some(mut j) = self.joint.take() else { return };
        let r = self.timed(|s| s.components[j.comp].instance.get_boolean(&j.vrs, &mut j.flags));
        if status(&r) < self.error_from && j.flags != j.last {
            j.last.copy_from_slice(&j.flags);
            for (f, label) in j.flags.iter().zip(&j.labels) {
                if *f != 0 && !j.first.iter().any(|(l, _)| l == label) {
                    j.first.push((label.clone(), t));
                }
            }
        }
        self.joint = Some(j);
    }

    fn read_dep(&mut self, dep_comps: &[usize]) -> Result<(), String> {
        for &c in dep_comps {
            self.get_dep(c)?;
        }
        Ok(())
    }

    /// The last row under a conforming master: the input-dependent outputs need a step under
    /// the row's inputs; one more step of those components, not recorded otherwise (NaN when
    /// that fails).
    fn observe_dep_after(&mut self, dep_comps: &[usize], t: f64, dt: f64) {
        for &c in dep_comps {
            let ok = !self.comps[c].in_names.is_empty()
                && self.comps[c].in_buf.iter().all(|x| x.is_finite())
                && self.set_in(c).is_ok()
                && self.do_step(c, t, dt).is_ok()
                && self.get_dep(c).is_ok();
            if !ok {
                self.comps[c].dep.fill(f64::NAN);
            }
        }
    }

    /// The first component of `group` with a non-finite output (its sum is not finite).
    fn non_finite(&self, group: &[usize]) -> Option<usize> {
        group.iter().copied().find(|&c| !self.comps[c].out.iter().sum::<f64>().is_finite())
    }
}

/// The CPU time of the calling thread, s.
fn thread_cpu_time() -> f64 {
    cpu_clock(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// The CPU time of this process, s (NaN when the clock cannot be read).
pub fn process_cpu_time() -> f64 {
    cpu_clock(libc::CLOCK_PROCESS_CPUTIME_ID)
}

fn cpu_clock(clock: libc::clockid_t) -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid timespec to write; both CPU-time clocks exist on every Linux
    if unsafe { libc::clock_gettime(clock, &mut ts) } != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

/// The communication points (n + 2) and step sizes (n + 1) of a run.
struct Clock {
    times: Vec<f64>,
    steps: Vec<f64>,
}

fn read_f64(path: &std::path::Path, what: &str) -> Result<Vec<f64>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{what} {}: {e}", path.display()))?;
    if bytes.len() % 8 != 0 {
        return Err(format!("{what} {}: {} bytes, not a sequence of f64", path.display(), bytes.len()));
    }
    Ok(bytes.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))).collect())
}

/// `name` of `names`' position.
fn position(names: &[String], name: &str) -> Option<usize> {
    names.iter().position(|n| n == name)
}

fn push_unique(names: &mut Vec<String>, name: &str) {
    if position(names, name).is_none() {
        names.push(name.to_string());
    }
}

/// `base[k]` → k − 1 (k in 1..=n).
fn element(name: &str, base: &str, n: usize) -> Option<usize> {
    let k: usize = name.strip_prefix(base)?.strip_prefix('[')?.strip_suffix(']')?.parse().ok()?;
    (1..=n).contains(&k).then_some(k - 1)
}

/// What a run knows about the system before it starts (cosim.py's layout): the components'
/// reads, writes and sources, the groups the protocols go through, the columns.
struct Layout {
    names: Vec<String>,
    n: usize,
    t0: f64,
    dt: f64,
    clock: Clock,
    comps: Vec<Comp>,
    /// The feedthrough components in dependency order, those with inputs, the others, those
    /// with inputs, those with input-dependent logged outputs.
    ft: Vec<usize>,
    ft_in: Vec<usize>,
    nft: Vec<usize>,
    nft_in: Vec<usize>,
    dep_comps: Vec<usize>,
    /// (component, its outputs' indices, the values, the limit)
    reference: Option<(usize, Vec<usize>, Vec<f64>, f64)>,
    law_time: Option<(usize, usize)>,
    cols: Vec<Src>,
    header: Vec<String>,
    /// (column, component, dep index) of the input-dependent outputs
    dep_cols: Vec<(usize, usize, usize)>,
    joint: Option<Joint>,
}

fn component_index(names: &[String], n: &str) -> Result<usize, String> {
    position(names, n).ok_or_else(|| format!("the system has no component '{n}' (components: {})", names.join(", ")))
}

fn layout(sys: &System, plan: &Plan, opt: &Options) -> Result<Layout, String> {
    let ncomp = sys.components.len();
    let names: Vec<String> = sys.components.iter().map(|c| c.name.clone()).collect();
    let comp_index = |n: &str| component_index(&names, n);
    let t0 = sys.structure.start_time;
    let dt = sys.structure.step;
    let t_end = opt.t_end.unwrap_or(sys.structure.stop_time);
    if !t_end.is_finite() {
        return Err(format!("t_end {t_end} is not a number"));
    }
    let n_f = ((t_end - t0) / dt).round_ties_even();
    if !(n_f >= 0.0) {
        return Err(format!("t_end {t_end} s is before the start time {t0} s"));
    }
    let n = n_f as usize;
    let times = match &plan.times {
        Some(f) => read_f64(f, "times")?,
        None => (0..n + 2).map(|k| t0 + k as f64 * dt).collect(),
    };
    let steps = match &plan.steps {
        Some(f) => read_f64(f, "steps")?,
        None => vec![dt; n + 1],
    };
    if times.len() < n + 2 || steps.len() < n + 1 {
        return Err(format!(
            "the plan's clock has {} communication points and {} steps; the run needs {} and {}",
            times.len(),
            steps.len(),
            n + 2,
            n + 1
        ));
    }
    let clock = Clock { times, steps };

    // the connections, checked against the modelDescriptions
    let mut into: Vec<Vec<usize>> = vec![Vec::new(); ncomp];
    let conns = sys.structure.connections.clone();
    for (i, cn) in conns.iter().enumerate() {
        let (a, b) = (comp_index(&cn.start_element)?, comp_index(&cn.end_element)?);
        let (ca, cb) = (&sys.components[a], &sys.components[b]);
        let va = ca.variables.get(&cn.start_connector);
        if !va.is_some_and(|v| v.causality == Causality::Output && v.kind == Kind::Real) {
            return Err(format!("connection {}.{}: not a Real output of {}", cn.start_element, cn.start_connector, ca.fmu));
        }
        let vb = cb.variables.get(&cn.end_connector);
        if !vb.is_some_and(|v| v.causality == Causality::Input && v.kind == Kind::Real) {
            return Err(format!("connection {}.{}: not a Real input of {}", cn.end_element, cn.end_connector, cb.fmu));
        }
        if into[b].iter().any(|&j| conns[j].end_connector == cn.end_connector) {
            return Err(format!("{}.{} is the end of two connections", cn.end_element, cn.end_connector));
        }
        into[b].push(i);
    }
    let mut comps: Vec<Comp> = Vec::with_capacity(ncomp);
    for (c, cname) in names.iter().enumerate() {
        let in_names: Vec<String> = into[c].iter().map(|&j| conns[j].end_connector.clone()).collect();
        let mut out_names = Vec::new();
        for cn in conns.iter().filter(|cn| &cn.start_element == cname) {
            push_unique(&mut out_names, &cn.start_connector);
        }
        let vars = &sys.components[c].variables;
        let feedthrough = !in_names.is_empty()
            && out_names.iter().any(|o| match vars.get(o).and_then(|v| v.depends_on.as_ref()) {
                None => true,
                Some(d) => d.iter().any(|x| in_names.contains(x)),
            });
        comps.push(Comp {
            feedthrough,
            out_names,
            dep_names: Vec::new(),
            in_names,
            out_vr: Vec::new(),
            out: Vec::new(),
            dep_vr: Vec::new(),
            dep: Vec::new(),
            in_vr: Vec::new(),
            in_buf: Vec::new(),
            sources: Vec::new(),
            linear: None,
            lag: None,
        });
    }
    // what the time series logs from each component
    let mut logged_in: Vec<Vec<String>> = vec![Vec::new(); ncomp];
    for (src, name) in &plan.columns {
        if let Some(cn) = src.strip_suffix(".input") {
            let c = position(&names, cn).ok_or_else(|| format!("the time series logs inputs of '{cn}', which the system does not have"))?;
            logged_in[c].push(name.clone());
        } else if let Some(c) = position(&names, src) {
            let v = sys.components[c].variables.get(name);
            let Some(v) = v.filter(|v| v.causality == Causality::Output) else {
                return Err(format!("the time series logs '{name}', which is not an output of {}", sys.components[c].fmu));
            };
            if v.kind != Kind::Real {
                return Err(format!("{}: '{name}' is a {}, not a Real", sys.components[c].fmu, v.kind.name()));
            }
            let dep = match &v.depends_on {
                None => true,
                Some(d) => !d.is_empty(),
            };
            if !comps[c].feedthrough && dep {
                push_unique(&mut comps[c].dep_names, name);
            } else {
                push_unique(&mut comps[c].out_names, name);
            }
        } else if !matches!(src.as_str(), "t" | "x_ed" | "ee_err") {
            return Err(format!("column source '{src}' is neither a component, '<component>.input', 't', 'x_ed' nor 'ee_err'"));
        }
    }
    for (cn, reads) in &plan.extra_reads {
        let c = comp_index(cn)?;
        for r in reads {
            push_unique(&mut comps[c].out_names, r);
        }
    }
    let reference = match &plan.reference {
        None => None,
        Some(r) => {
            let c = comp_index(&r.component)?;
            for o in &r.outputs {
                push_unique(&mut comps[c].out_names, o);
            }
            let idx: Vec<usize> = r.outputs.iter().map(|o| position(&comps[c].out_names, o).expect("added")).collect();
            let m = idx.len();
            let values = match &r.file {
                Some(f) => read_f64(f, "reference")?,
                None => r.values.clone(),
            };
            if values.len() != (n + 1) * m {
                return Err(format!(
                    "the reference holds {} values; the run needs {} ({} communication points x {m} outputs)",
                    values.len(),
                    (n + 1) * m,
                    n + 1
                ));
            }
            Some((c, idx, values, r.limit))
        }
    };
    let law_time = match &plan.law_time {
        None => None,
        Some((cn, o)) => {
            let c = comp_index(cn)?;
            push_unique(&mut comps[c].out_names, o);
            Some((c, position(&comps[c].out_names, o).expect("added")))
        }
    };
    // value references, buffers, sources and transformations
    for c in 0..ncomp {
        let comp = &sys.components[c];
        let k = &mut comps[c];
        k.out_vr = comp.vrs(&k.out_names, Kind::Real)?;
        k.dep_vr = comp.vrs(&k.dep_names, Kind::Real)?;
        k.in_vr = comp.vrs(&k.in_names, Kind::Real)?;
        k.out = vec![0.0; k.out_vr.len()];
        k.dep = vec![0.0; k.dep_vr.len()];
        k.in_buf = vec![0.0; k.in_vr.len()];
    }
    for c in 0..ncomp {
        let mut sources: Vec<(usize, Vec<usize>, Vec<usize>)> = Vec::new();
        for (i, &j) in into[c].iter().enumerate() {
            let s = comp_index(&conns[j].start_element)?;
            let si = position(&comps[s].out_names, &conns[j].start_connector).expect("a connected output");
            match sources.iter_mut().find(|(x, _, _)| *x == s) {
                Some((_, di, sis)) => {
                    di.push(i);
                    sis.push(si);
                }
                None => sources.push((s, vec![i], vec![si])),
            }
        }
        let linear = into[c]
            .iter()
            .any(|&j| conns[j].factor != 1.0 || conns[j].offset != 0.0)
            .then(|| (into[c].iter().map(|&j| conns[j].factor).collect(), into[c].iter().map(|&j| conns[j].offset).collect()));
        comps[c].sources = sources;
        comps[c].linear = linear;
    }
    if let Some(lag) = &plan.lag {
        let c = comp_index(&lag.component)?;
        let mut idx = Vec::new();
        for ch in &lag.inputs {
            let i = position(&comps[c].in_names, ch).ok_or_else(|| {
                format!("lag channel '{ch}' is not a connected input of '{}' (one of {})", lag.component, comps[c].in_names.join(", "))
            })?;
            idx.push(i);
        }
        let m = idx.len();
        comps[c].lag = Some(LagState { idx, a: lag.a, beta: lag.beta, y: vec![0.0; m], started: false });
    }
    // the feedthrough components ordered so that each comes after those that feed it
    let ft_all: Vec<usize> = (0..ncomp).filter(|&c| comps[c].feedthrough).collect();
    let mut ft: Vec<usize> = Vec::new();
    let mut pending: Vec<usize> = ft_all.clone();
    while !pending.is_empty() {
        let ready: Vec<usize> = pending
            .iter()
            .copied()
            .filter(|&c| comps[c].sources.iter().all(|(s, _, _)| !comps[*s].feedthrough || ft.contains(s)))
            .collect();
        if ready.is_empty() {
            let mut left: Vec<&str> = pending.iter().map(|&c| names[c].as_str()).collect();
            left.sort();
            return Err(format!("algebraic loop between the feedthrough components {}", left.join(", ")));
        }
        pending.retain(|c| !ready.contains(c));
        ft.extend(ready);
    }
    let nft: Vec<usize> = (0..ncomp).filter(|&c| !comps[c].feedthrough).collect();
    let nft_in: Vec<usize> = nft.iter().copied().filter(|&c| !comps[c].in_names.is_empty()).collect();
    let dep_comps: Vec<usize> = nft.iter().copied().filter(|&c| !comps[c].dep_names.is_empty()).collect();
    let ft_in: Vec<usize> = ft.iter().copied().filter(|&c| !comps[c].in_names.is_empty()).collect();

    // the row layout
    let m_ref = reference.as_ref().map_or(0, |r| r.1.len());
    let mut cols: Vec<Src> = Vec::with_capacity(plan.columns.len());
    let mut header: Vec<String> = Vec::with_capacity(plan.columns.len());
    for (src, name) in &plan.columns {
        let col = if src == "t" {
            Src::T
        } else if src == "x_ed" || src == "ee_err" {
            let i = element(name, src, m_ref).ok_or_else(|| match reference {
                None => format!("column {src} '{name}' needs a reference"),
                Some(_) => format!("column {src} '{name}' is not one of {src}[1..{m_ref}]"),
            })?;
            if src == "x_ed" {
                Src::Reference(i)
            } else {
                Src::Error(i)
            }
        } else if let Some(cn) = src.strip_suffix(".input") {
            let c = comp_index(cn)?;
            match position(&comps[c].in_names, name) {
                Some(i) => Src::In(c, i),
                None => {
                    let comp = &sys.components[c];
                    let v = comp.variables.get(name).filter(|v| v.causality == Causality::Input && v.kind == Kind::Real);
                    let v = v.ok_or_else(|| format!("the time series logs input '{name}', which {} does not have", comp.fmu))?;
                    Src::Const(v.start.unwrap_or(0.0))
                }
            }
        } else {
            let c = comp_index(src)?;
            match position(&comps[c].dep_names, name) {
                Some(i) => Src::Dep(c, i),
                None => Src::Out(c, position(&comps[c].out_names, name).expect("logged")),
            }
        };
        header.push(match col {
            Src::T | Src::Reference(_) | Src::Error(_) => name.clone(),
            _ => format!("{src}.{name}"),
        });
        cols.push(col);
    }
    let dep_cols: Vec<(usize, usize, usize)> =
        cols.iter().enumerate().filter_map(|(j, s)| if let Src::Dep(c, i) = s { Some((j, *c, *i)) } else { None }).collect();
    let joint = match &plan.joint_flags {
        None => None,
        Some(j) => {
            let c = comp_index(&j.component)?;
            let vrs = sys.components[c].vrs(&j.names, Kind::Boolean)?;
            let labels = if j.labels.is_empty() { j.names.clone() } else { j.labels.clone() };
            if labels.len() != vrs.len() {
                return Err(format!("joint flags: {} labels for {} flags", labels.len(), vrs.len()));
            }
            Some(Joint { comp: c, flags: vec![0; vrs.len()], last: vec![0; vrs.len()], vrs, labels, first: Vec::new() })
        }
    };
    Ok(Layout { names, n, t0, dt, clock, comps, ft, ft_in, nft, nft_in, dep_comps, reference, law_time, cols, header, dep_cols, joint })
}

/// Runs the system (loaded, in initialization mode) under `plan` and `opt`.
pub fn run(sys: &mut System, plan: &Plan, opt: &Options) -> Result<Outcome, String> {
    run_into(sys, plan, opt, Vec::new())
}

/// [`run`] with the rows written into `buffer` (cleared first; its memory reused: a server
/// hands the last run's `Outcome::data` back, so that a run does not fault in megabytes of
/// fresh pages).
pub fn run_into(sys: &mut System, plan: &Plan, opt: &Options, buffer: Vec<f64>) -> Result<Outcome, String> {
    let Layout { names, n, t0, dt, clock, comps, ft, ft_in, nft, nft_in, dep_comps, reference, law_time, cols, header, dep_cols, joint } =
        layout(sys, plan, opt)?;
    let comp_index = |n: &str| component_index(&names, n);
    let ncomp = names.len();
    let m_ref = reference.as_ref().map_or(0, |r| r.1.len());
    let ncols = cols.len();
    let mut data = buffer;
    data.clear();
    data.resize((n + 1) * ncols, f64::NAN);
    let mut ee_err = vec![0.0; m_ref];

    let mut run = Run { sys, comps, error_from: if opt.strict { 1 } else { 2 }, time_fmus: opt.time_fmus, fmu_time: Duration::ZERO, joint };

    // reads in initialization mode (the controller's limits)
    let mut init_reads = Vec::new();
    for (cn, reads) in &plan.init_reads {
        let c = comp_index(cn)?;
        let vrs = run.sys.components[c].vrs(reads, Kind::Real)?;
        let mut v = vec![0.0; vrs.len()];
        let r = run.timed(|s| s.components[c].instance.get_real(&vrs, &mut v));
        run.check(c, r, &|| "fmi2GetReal".into())?;
        init_reads.push(v);
    }
    // initial exchange in initialization mode: the non-feedthrough components' outputs, then
    // the feedthrough components in dependency order (inputs set, outputs read)
    for &c in &nft {
        run.get_out(c)?;
    }
    for &c in &ft {
        if !run.comps[c].in_names.is_empty() {
            run.inputs(c);
            run.set_in(c)?;
        }
        run.get_out(c)?;
    }
    for c in 0..ncomp {
        let r = run.sys.components[c].instance.exit_initialization_mode();
        if status(&r) >= 2 {
            run.sys.collect_log();
            let comp = &run.sys.components[c];
            return Err(format!("{}: initialization failed: {}", comp.fmu, comp.last_error()));
        }
    }
    run.sample_joint_limits(t0);

    let master = opt.master;
    let conforming = master != Master::Feedthrough;
    let mut diverged = false;
    let mut reason = String::new();
    let mut law_time_offset = 0.0f64;
    let mut rows = 0usize;
    let mut steps = 0usize;
    let cpu0 = thread_cpu_time();
    let wall0 = Instant::now();
    let looped: Result<(), String> = (|| {
        for k in 0..=n {
            let t = clock.times[k];
            let last = k == n;
            // every component's outputs at t, as this master transfers them
            match master {
                Master::Feedthrough => {
                    for &c in &nft {
                        run.get_out(c)?;
                    }
                    if let Some(bad) = run.non_finite(&nft) {
                        diverged = true;
                        reason = format!("non-finite {} outputs at t = {t:.3} s", names[bad]);
                        break;
                    }
                    for &c in &ft {
                        if !run.comps[c].in_names.is_empty() {
                            run.inputs(c);
                            run.set_in(c)?;
                        }
                        run.get_out(c)?;
                    }
                }
                Master::Gs => {
                    // the feedthrough components' inputs hold the values since the last step
                    for &c in &ft {
                        run.step(c, k, &clock)?;
                        run.get_out(c)?;
                    }
                }
                Master::Jacobi => {}
            }
            // the inputs for the step from t (the harness's lag advances here, once per step)
            for &c in &nft_in {
                run.inputs(c);
            }
            if master == Master::Jacobi {
                for &c in &ft_in {
                    run.inputs(c);
                }
            }
            let ft_bad = run.non_finite(&ft).is_some();
            let dep_now = master == Master::Feedthrough && !ft_bad;
            if dep_now {
                // the inputs are the outputs read so far, all finite
                for &c in &nft_in {
                    run.set_in(c)?;
                }
                run.read_dep(&dep_comps)?;
            }
            let mut err = 0.0f64;
            if let Some((c, idx, values, _)) = &reference {
                let out = &run.comps[*c].out;
                let xr = &values[k * m_ref..(k + 1) * m_ref];
                let mut sq = 0.0;
                for i in 0..m_ref {
                    ee_err[i] = out[idx[i]] - xr[i];
                    sq += ee_err[i] * ee_err[i];
                }
                err = sq.sqrt();
            }
            if let Some((c, i)) = law_time {
                let off = (run.comps[c].out[i] - t).abs();
                if off > law_time_offset {
                    law_time_offset = off;
                }
            }
            let row = &mut data[k * ncols..(k + 1) * ncols];
            for (x, s) in row.iter_mut().zip(&cols) {
                *x = match *s {
                    Src::T => t,
                    Src::Reference(i) => reference.as_ref().expect("a reference").2[k * m_ref + i],
                    Src::Error(i) => ee_err[i],
                    Src::Out(c, i) => run.comps[c].out[i],
                    Src::Dep(c, i) => {
                        if dep_now {
                            run.comps[c].dep[i]
                        } else {
                            f64::NAN // known after the step (conforming masters)
                        }
                    }
                    Src::In(c, i) => run.comps[c].in_buf[i],
                    Src::Const(v) => v,
                };
            }
            rows = k + 1;
            let limit = reference.as_ref().map_or(f64::INFINITY, |r| r.3);
            let stop = ft_bad || err > limit;
            if stop {
                diverged = true;
                reason = match (&reference, run.non_finite(&ft)) {
                    (None, Some(bad)) => format!("non-finite {} outputs at t = {t:.3} s", names[bad]),
                    _ => format!("end-effector error {} m at t = {t:.3} s", fmt_g3(err)),
                };
            }
            if stop || last {
                if conforming && !dep_comps.is_empty() {
                    run.observe_dep_after(&dep_comps, t, dt);
                    for &(j, c, i) in &dep_cols {
                        data[k * ncols + j] = run.comps[c].dep[i];
                    }
                }
                break;
            }
            match master {
                Master::Feedthrough => {
                    for &c in &ft {
                        run.step(c, k, &clock)?;
                    }
                    for &c in &nft {
                        run.step(c, k, &clock)?;
                    }
                }
                Master::Gs => {
                    for &c in &nft_in {
                        run.set_in(c)?;
                    }
                    for &c in &nft {
                        run.step(c, k, &clock)?;
                    }
                    for &c in &nft {
                        run.get_out(c)?;
                    }
                    run.read_dep(&dep_comps)?;
                    for &c in &ft_in {
                        run.inputs(c);
                        run.set_in(c)?;
                    }
                }
                Master::Jacobi => {
                    for &c in &nft_in {
                        run.set_in(c)?;
                    }
                    for &c in &ft_in {
                        run.set_in(c)?;
                    }
                    for &c in &ft {
                        run.step(c, k, &clock)?;
                    }
                    for &c in &nft {
                        run.step(c, k, &clock)?;
                    }
                    for &c in &nft {
                        run.get_out(c)?;
                    }
                    run.read_dep(&dep_comps)?;
                    for &c in &ft {
                        run.get_out(c)?;
                    }
                }
            }
            steps = k + 1;
            if conforming {
                for &(j, c, i) in &dep_cols {
                    data[k * ncols + j] = run.comps[c].dep[i];
                }
                if let Some(bad) = run.non_finite(&nft) {
                    diverged = true;
                    reason = format!("non-finite {} outputs at t = {:.3} s", names[bad], t + dt);
                    break;
                }
            }
        }
        Ok(())
    })();
    if let Err(e) = looped {
        diverged = true;
        reason = e;
    }
    let wall_time = wall0.elapsed().as_secs_f64();
    let cpu_time = thread_cpu_time() - cpu0;
    // how the controller read the master
    let (mut final_reals, mut final_booleans) = (None, None);
    if let Some(f) = &plan.final_reads {
        let c = comp_index(&f.component)?;
        let rv = run.sys.components[c].vrs(&f.reals, Kind::Real)?;
        let bv = run.sys.components[c].vrs(&f.booleans, Kind::Boolean)?;
        let mut reals = vec![0.0; rv.len()];
        let mut bools = vec![0i32; bv.len()];
        let r = run.timed(|s| s.components[c].instance.get_real(&rv, &mut reals));
        let ok = run.check(c, r, &|| "fmi2GetReal".into()).is_ok() && {
            let r = run.timed(|s| s.components[c].instance.get_boolean(&bv, &mut bools));
            run.check(c, r, &|| "fmi2GetBoolean".into()).is_ok()
        };
        if ok {
            final_reals = Some(reals);
            final_booleans = Some(bools.iter().map(|b| *b != 0).collect());
        }
    }
    run.sys.collect_log();
    let warnings = run.sys.components.iter().map(|c| (c.name.clone(), c.warnings())).collect();
    data.truncate(rows * ncols);
    Ok(Outcome {
        master,
        columns: header,
        rows,
        data,
        diverged,
        reason,
        wall_time,
        cpu_time,
        time_in_fmus: run.fmu_time.as_secs_f64(),
        steps,
        start_time: t0,
        step: dt,
        warnings,
        init_reads,
        final_reals,
        final_booleans,
        law_time_offset,
        joint_limits: run.joint.map(|j| j.first).unwrap_or_default(),
    })
}

#[cfg(test)]
mod tests {
    use super::fmt_g3;

    #[test]
    fn formats_like_python_g3() {
        for (x, want) in [
            (2.0, "2"),
            (2.0004, "2"),
            (2.345, "2.35"),
            (0.000123456, "0.000123"),
            (1.5e-5, "1.5e-05"),
            (1234.0, "1.23e+03"),
            (999.6, "1e+03"),
            (12.0, "12"),
            (f64::NAN, "nan"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(fmt_g3(x), want, "{x}");
        }
    }
}
