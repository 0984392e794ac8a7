//! `FirstOrderLag`: `T ẏ = u − y`, `y(0) = y0`, integrated exactly over each step
//! (`y ← u + (y − u) e^(−h/T)`). Small, but it exercises every part of the FMI layer:
//! Real/Integer/Boolean/String variables, fixed and tunable parameters, an output with and
//! one without direct feedthrough, FMU states, and (test hook) a panic inside a step.

use fmi_export::model_description::{variables, Description, Var, Vr};
use fmi_export::{FmuModel, Logger, Reader, Values, Writer};

variables! {
    /// Value references, in declaration order.
    pub struct Vrs in tab {
        pub u: Vr = tab.add(Var::real("u").input().unit("1").start(0.0).describe("Input"));
        pub t: Vr = tab.add(Var::real("T").parameter().unit("s").min(0.0).max(1e6).start(0.5).describe("Time constant (> 0)"));
        pub y0: Vr = tab.add(Var::real("y0").parameter().unit("1").min(-1e6).max(1e6).start(0.0).describe("Initial output"));
        pub k: Vr = tab.add(Var::real("k").tunable().unit("1").min(-1e6).max(1e6).start(1.0).describe("Gain of the output ky (tunable)"));
        pub label: Vr = tab.add(Var::string("label").parameter().start_str("lag").describe("A free text, echoed in the log"));
        pub panic_on_step: Vr =
            tab.add(Var::boolean("testPanicOnStep").tunable().start_bool(false).describe("Test hook: panic inside fmi2DoStep"));
        pub nan_output: Vr = tab.add(
            Var::boolean("testNonFiniteOutput").tunable().start_bool(false).describe("Test hook: the output ky is NaN (the FMI layer must refuse it)"),
        );
        pub y: Vr = tab.add(Var::real("y").output().unit("1").describe("Lag output (no direct feedthrough)"));
        pub e: Vr = tab.add(Var::real("e").output().unit("1").depends_on(&[u]).describe("Error u - y (direct feedthrough of u)"));
        pub ky: Vr = tab.add(Var::real("ky").output().unit("1").describe("k * y"));
        pub steps: Vr = tab.add(Var::integer("steps").output().describe("Number of completed steps"));
    }
}

fmi_export::described!(Vrs, identifier: "FirstOrderLag", description: "First-order lag T dy/dt = u - y", stop: 5.0, step: 0.01);

#[derive(Clone, Debug, Default)]
pub struct Lag {
    y: f64,
    steps: i32,
}

impl Lag {
    fn outputs(&self, v: &mut Values) {
        let r = vrs();
        v.real[r.y] = self.y;
        v.real[r.e] = v.real[r.u] - self.y;
        v.real[r.ky] = if v.boolean[r.nan_output] { f64::NAN } else { v.real[r.k] * self.y };
        v.integer[r.steps] = self.steps;
    }
}

impl FmuModel for Lag {
    fn description() -> &'static Description {
        description()
    }

    fn new(_ctx: &fmi_export::Context) -> Result<Self, String> {
        Ok(Lag::default())
    }

    fn exit_initialization(&mut self, v: &mut Values, _t0: f64, log: &Logger) -> Result<(), String> {
        let r = vrs();
        if !(v.real[r.t] > 0.0) {
            return Err(format!("parameter 'T' must be > 0, got {}", v.real[r.t]));
        }
        self.y = v.real[r.y0];
        self.steps = 0;
        log.info(&format!("initialized '{}' with T = {}", v.string[r.label], v.real[r.t]));
        self.outputs(v);
        Ok(())
    }

    fn update_outputs(&mut self, v: &mut Values, _t: f64, _inputs_time: f64, initialized: bool, _log: &Logger) -> Result<(), String> {
        if !initialized {
            self.y = v.real[vrs().y0];
        }
        self.outputs(v);
        Ok(())
    }

    fn do_step(&mut self, v: &mut Values, _t: f64, h: f64, _log: &Logger) -> Result<(), String> {
        let r = vrs();
        if v.boolean[r.panic_on_step] {
            panic!("test hook: testPanicOnStep is set");
        }
        let (u, tc) = (v.real[r.u], v.real[r.t]);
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
