//! `FirstOrderLag`: `T ẏ = u − y`, `y(0) = y0`, integrated exactly over each step
//! (`y ← u + (y − u) e^(−h/T)`). Small, but it exercises every part of the FMI layer:
//! Real/Integer/Boolean/String variables, fixed and tunable parameters, an output with and
//! one without direct feedthrough, FMU states, and (test hook) a panic inside a step.

use fmi_export::model_description::{Description, Table, Var};
use fmi_export::{FmuModel, Logger, Reader, Values, Writer};
use std::sync::OnceLock;

/// Value references, fixed by the order of [`table`].
pub struct Vrs {
    pub u: u32,
    pub t: u32,
    pub y0: u32,
    pub k: u32,
    pub label: u32,
    pub panic_on_step: u32,
    pub y: u32,
    pub e: u32,
    pub ky: u32,
    pub steps: u32,
}

fn build() -> (Table, Vrs) {
    let mut t = Table::new();
    let u = t.add(Var::real("u").input().unit("1").start(0.0).describe("Input"));
    let tc = t.add(Var::real("T").parameter().unit("s").min(0.0).start(0.5).describe("Time constant (> 0)"));
    let y0 = t.add(Var::real("y0").parameter().unit("1").start(0.0).describe("Initial output"));
    let k = t.add(Var::real("k").tunable().unit("1").start(1.0).describe("Gain of the output ky (tunable)"));
    let label = t.add(Var::string("label").parameter().start_str("lag").describe("A free text, echoed in the log"));
    let panic_on_step = t.add(Var::boolean("testPanicOnStep").tunable().start_bool(false).describe("Test hook: panic inside fmi2DoStep"));
    let y = t.add(Var::real("y").output().unit("1").describe("Lag output (no direct feedthrough)"));
    let e = t.add(Var::real("e").output().unit("1").depends_on(&[u]).describe("Error u - y (direct feedthrough of u)"));
    let ky = t.add(Var::real("ky").output().unit("1").describe("k * y"));
    let steps = t.add(Var::integer("steps").output().describe("Number of completed steps"));
    (t, Vrs { u, t: tc, y0, k, label, panic_on_step, y, e, ky, steps })
}

fn statics() -> &'static (Description, Vrs) {
    static D: OnceLock<(Description, Vrs)> = OnceLock::new();
    D.get_or_init(|| {
        let (t, v) = build();
        let info = fmi_export::model_info("FirstOrderLag", "FirstOrderLag", "First-order lag T dy/dt = u - y", 5.0, 0.01);
        (Description::new(info, t).expect("valid table"), v)
    })
}

pub fn vrs() -> &'static Vrs {
    &statics().1
}

#[derive(Clone, Debug, Default)]
pub struct Lag {
    y: f64,
    steps: i32,
}

impl Lag {
    fn outputs(&self, v: &mut Values) {
        let r = vrs();
        v.real[r.y as usize] = self.y;
        v.real[r.e as usize] = v.real[r.u as usize] - self.y;
        v.real[r.ky as usize] = v.real[r.k as usize] * self.y;
        v.integer[r.steps as usize] = self.steps;
    }
}

impl FmuModel for Lag {
    fn description() -> &'static Description {
        &statics().0
    }

    fn new(_ctx: &fmi_export::Context) -> Result<Self, String> {
        Ok(Lag::default())
    }

    fn exit_initialization(&mut self, v: &mut Values, _t0: f64, log: &Logger) -> Result<(), String> {
        let r = vrs();
        if !(v.real[r.t as usize] > 0.0) {
            return Err(format!("parameter 'T' must be > 0, got {}", v.real[r.t as usize]));
        }
        self.y = v.real[r.y0 as usize];
        self.steps = 0;
        log.info(&format!("initialized '{}' with T = {}", v.string[r.label as usize], v.real[r.t as usize]));
        self.outputs(v);
        Ok(())
    }

    fn update_outputs(&mut self, v: &mut Values, _t: f64, _inputs_time: f64, initialized: bool, _log: &Logger) -> Result<(), String> {
        if !initialized {
            self.y = v.real[vrs().y0 as usize];
        }
        self.outputs(v);
        Ok(())
    }

    fn do_step(&mut self, v: &mut Values, _t: f64, h: f64, _log: &Logger) -> Result<(), String> {
        let r = vrs();
        if v.boolean[r.panic_on_step as usize] {
            panic!("test hook: testPanicOnStep is set");
        }
        let (u, tc) = (v.real[r.u as usize], v.real[r.t as usize]);
        self.y = u + (self.y - u) * (-h / tc).exp();
        self.steps += 1;
        self.outputs(v);
        Ok(())
    }

    fn save(&self, w: &mut Writer) {
        w.f64(self.y);
        w.i32(self.steps);
    }

    fn load(&mut self, _v: &Values, r: &mut Reader, _initialized: bool) -> Result<(), String> {
        self.y = r.f64()?;
        self.steps = r.i32()?;
        Ok(())
    }
}

fmi_export::export_fmu!(Lag);
