//! A closed controller + plant co-simulation through the generic FMI entry points (the
//! functions the C export calls), with the three ways masters order their calls.

#![allow(dead_code)] // shared by several test crates, each using part of it

use fmi_export::{api, Context, FmuModel, Instance, Logger};
use fmu_controller::ControllerFmu;
use fmu_plant::PlantFmu;
use std::ffi::c_void;

/// How a master orders the calls of one communication step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Master {
    /// Set the controller's inputs, read its outputs at once, then step both (not allowed
    /// by FMI 2.0 §4.2.4 after initialization, but what ModelStructure-ordering masters do).
    Feedthrough,
    /// FMI 2.0-conforming Gauss-Seidel, controller first: step it, read it, set the plant,
    /// step the plant, read it, set the controller.
    GaussSeidel,
    /// Every FMU steps, then the values are exchanged (libcosim, ecos, PyFMI, FMPy-SSP).
    Jacobi,
    /// Jacobi, and after the exchange every FMU's inputs set again and its outputs read again
    /// (not transferred): what ecos does after each step.
    JacobiRereading,
}

/// `n` consecutive value references from `vr`.
fn range(vr: u32, n: u32) -> impl Iterator<Item = u32> {
    vr..vr + n
}

fn refs(list: &[(u32, u32)]) -> Vec<u32> {
    list.iter().flat_map(|&(vr, n)| range(vr, n)).collect()
}

pub struct Loop {
    pub plant: *mut c_void,
    pub ctl: *mut c_void,
    p_out: Vec<u32>,
    c_in: Vec<u32>,
    c_out: Vec<u32>,
    p_in: Vec<u32>,
    p_ee: Vec<u32>,
    pub state: Vec<f64>,
    pub cmd: Vec<f64>,
    pub ee: Vec<f64>,
    pub h: f64,
    pub master: Master,
}

/// An instance in initialization mode, with Boolean and Real variables set.
fn instance<M: FmuModel>(bools: &[(u32, bool)], reals: &[(u32, f64)]) -> *mut c_void {
    let ctx = Context { instance_name: "loop".into(), resources: None };
    let mut inst = Box::new(Instance::<M>::new(Logger::silent("loop"), ctx).unwrap());
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    for &(vr, b) in bools {
        inst.set_boolean(&[vr], &[b]).unwrap();
    }
    for &(vr, x) in reals {
        inst.set_real(&[vr], &[x]).unwrap();
    }
    Box::into_raw(inst) as *mut c_void
}

/// The instance behind a pointer made by [`instance`].
pub fn inst<M: FmuModel>(c: *mut c_void) -> &'static mut Instance<M> {
    // SAFETY: made by `instance::<M>` and alive while the loop is.
    unsafe { &mut *(c as *mut Instance<M>) }
}

impl Loop {
    /// Both FMUs with default parameters (`predict` = `sampling.predict`), the initial
    /// exchange done in initialization mode as every master does it.
    pub fn new(master: Master, predict: bool, h: f64) -> Loop {
        Self::configured(master, h, &[(fmu_controller::vrs().predict, predict)], &[])
    }

    /// As [`Loop::new`], with controller Booleans and plant Reals (parameters or held
    /// inputs such as an external wrench) set in initialization mode.
    pub fn configured(master: Master, h: f64, ctl_bools: &[(u32, bool)], plant_reals: &[(u32, f64)]) -> Loop {
        Self::configured_all(master, h, ctl_bools, &[], &[], plant_reals)
    }

    /// As [`Loop::configured`], with controller Reals and plant Booleans too.
    pub fn configured_all(
        master: Master,
        h: f64,
        ctl_bools: &[(u32, bool)],
        ctl_reals: &[(u32, f64)],
        plant_bools: &[(u32, bool)],
        plant_reals: &[(u32, f64)],
    ) -> Loop {
        let (p, c) = (fmu_plant::vrs(), fmu_controller::vrs());
        let mut l = Loop {
            plant: instance::<PlantFmu>(plant_bools, plant_reals),
            ctl: instance::<ControllerFmu>(ctl_bools, ctl_reals),
            // the shared interface, by the same declaration on both sides
            p_out: p.state.all(),
            c_in: c.state.all(),
            c_out: c.commands.all(),
            p_in: p.commands.all(),
            p_ee: refs(&[(p.ee_position, 3)]),
            state: vec![0.0; 32],
            cmd: vec![0.0; 11],
            ee: vec![0.0; 3],
            h,
            master,
        };
        l.plant_to_controller();
        l.controller_to_plant();
        // SAFETY: live instances of the right types.
        unsafe {
            assert_eq!(api::with::<PlantFmu>(l.plant, "exit", |i| i.exit_initialization_mode()), 0);
            assert!(api::with::<ControllerFmu>(l.ctl, "exit", |i| i.exit_initialization_mode()) <= 1);
        }
        l
    }

    fn plant_to_controller(&mut self) {
        // SAFETY: live instances of the right types; the slices outlive the calls.
        unsafe {
            assert_eq!(api::get_real::<PlantFmu>(self.plant, self.p_out.as_ptr(), self.p_out.len(), self.state.as_mut_ptr()), 0);
            assert_eq!(api::get_real::<PlantFmu>(self.plant, self.p_ee.as_ptr(), 3, self.ee.as_mut_ptr()), 0);
            assert_eq!(api::set_real::<ControllerFmu>(self.ctl, self.c_in.as_ptr(), self.c_in.len(), self.state.as_ptr()), 0);
        }
    }

    fn controller_to_plant(&mut self) {
        // SAFETY: as above.
        unsafe {
            assert!(api::get_real::<ControllerFmu>(self.ctl, self.c_out.as_ptr(), self.c_out.len(), self.cmd.as_mut_ptr()) <= 1);
            assert_eq!(api::set_real::<PlantFmu>(self.plant, self.p_in.as_ptr(), self.p_in.len(), self.cmd.as_ptr()), 0);
        }
    }

    fn step_controller(&mut self, t: f64) {
        // SAFETY: as above.
        unsafe { assert!(api::do_step::<ControllerFmu>(self.ctl, t, self.h, 1) <= 1) };
    }

    fn step_plant(&mut self, t: f64) {
        // SAFETY: as above.
        unsafe { assert_eq!(api::do_step::<PlantFmu>(self.plant, t, self.h, 1), 0) };
    }

    /// The communication step from `k h` to `(k + 1) h`; afterwards `state`/`ee` hold the
    /// plant at `(k + 1) h`.
    pub fn step(&mut self, k: usize) {
        let t = k as f64 * self.h;
        match self.master {
            Master::Feedthrough => {
                if k > 0 {
                    self.plant_to_controller();
                }
                self.controller_to_plant();
                self.step_controller(t);
                self.step_plant(t);
                // SAFETY: as above.
                unsafe {
                    assert_eq!(api::get_real::<PlantFmu>(self.plant, self.p_out.as_ptr(), self.p_out.len(), self.state.as_mut_ptr()), 0);
                    assert_eq!(api::get_real::<PlantFmu>(self.plant, self.p_ee.as_ptr(), 3, self.ee.as_mut_ptr()), 0);
                }
            }
            Master::GaussSeidel => {
                self.step_controller(t);
                self.controller_to_plant();
                self.step_plant(t);
                self.plant_to_controller();
            }
            Master::Jacobi | Master::JacobiRereading => {
                self.step_controller(t);
                self.step_plant(t);
                // read both, then set both
                // SAFETY: as above.
                unsafe {
                    assert!(api::get_real::<ControllerFmu>(self.ctl, self.c_out.as_ptr(), self.c_out.len(), self.cmd.as_mut_ptr()) <= 1);
                }
                self.plant_to_controller();
                // SAFETY: as above.
                unsafe { assert_eq!(api::set_real::<PlantFmu>(self.plant, self.p_in.as_ptr(), self.p_in.len(), self.cmd.as_ptr()), 0) };
                if self.master == Master::JacobiRereading {
                    let mut again = vec![0.0; self.c_out.len()];
                    // SAFETY: as above.
                    unsafe {
                        assert_eq!(api::set_real::<ControllerFmu>(self.ctl, self.c_in.as_ptr(), self.c_in.len(), self.state.as_ptr()), 0);
                        assert!(api::get_real::<ControllerFmu>(self.ctl, self.c_out.as_ptr(), self.c_out.len(), again.as_mut_ptr()) <= 1);
                    }
                }
            }
        }
    }

    /// Runs `n` steps and returns the plant's end-effector position after each.
    pub fn run(&mut self, n: usize) -> Vec<[f64; 3]> {
        (0..n)
            .map(|k| {
                self.step(k);
                [self.ee[0], self.ee[1], self.ee[2]]
            })
            .collect()
    }
}

impl Drop for Loop {
    fn drop(&mut self) {
        // SAFETY: created in `new`, freed once each.
        unsafe {
            api::free_instance::<PlantFmu>(self.plant);
            api::free_instance::<ControllerFmu>(self.ctl);
        }
    }
}

impl Loop {
    /// A Real of the controller, read now.
    pub fn controller_real(&mut self, vr: u32) -> f64 {
        let mut x = [0.0];
        // SAFETY: live instance of the right type.
        unsafe { assert!(api::get_real::<ControllerFmu>(self.ctl, &vr, 1, x.as_mut_ptr()) <= 1) };
        x[0]
    }
}
