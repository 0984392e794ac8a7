//! The FMUs' hot paths allocate nothing: a closed co-simulation loop of the controller and
//! the plant through the generic FMI entry points (fmi2SetReal, fmi2GetReal, fmi2DoStep,
//! as the C export calls them), counted by a global allocator on this thread.

use fmi_export::{api, Context, FmuModel, Instance, Logger};
use fmu_controller::ControllerFmu;
use fmu_plant::PlantFmu;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::c_void;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; the bookkeeping is thread-local and allocation-free.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            COUNT.with(|n| n.set(n.get() + 1));
        }
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, size: usize) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            COUNT.with(|n| n.set(n.get() + 1));
        }
        System.realloc(p, l, size)
    }
}

#[global_allocator]
static A: Counting = Counting;

fn instance<M: FmuModel>() -> *mut c_void {
    let ctx = Context { instance_name: "alloc".into(), resources: None };
    let mut inst = Box::new(Instance::<M>::new(Logger::silent("alloc"), ctx).unwrap());
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.enter_initialization_mode().unwrap();
    inst.exit_initialization_mode().unwrap();
    Box::into_raw(inst) as *mut c_void
}

fn range(vr: u32, n: u32) -> impl Iterator<Item = u32> {
    vr..vr + n
}

#[test]
fn a_co_simulation_step_allocates_nothing() {
    let (pc, cc) = (instance::<PlantFmu>(), instance::<ControllerFmu>());
    let (p, c) = (fmu_plant::vrs(), fmu_controller::vrs());
    // plant state outputs -> controller inputs, controller commands -> plant inputs
    let p_out: Vec<u32> = [(p.base_position, 3), (p.base_r, 9), (p.base_velocity, 3), (p.base_omega, 3), (p.q, 7), (p.qd, 7)]
        .iter()
        .flat_map(|&(vr, n)| range(vr, n))
        .collect();
    let c_in: Vec<u32> = [(c.base_position, 3), (c.base_r, 9), (c.base_velocity, 3), (c.base_omega, 3), (c.q, 7), (c.qd, 7)]
        .iter()
        .flat_map(|&(vr, n)| range(vr, n))
        .collect();
    let c_out: Vec<u32> = [(c.thrust, 1), (c.torque, 3), (c.tau, 7)].iter().flat_map(|&(vr, n)| range(vr, n)).collect();
    let p_in: Vec<u32> = [(p.thrust, 1), (p.torque, 3), (p.tau, 7)].iter().flat_map(|&(vr, n)| range(vr, n)).collect();
    let mut state = vec![0.0; p_out.len()];
    let mut cmd = vec![0.0; c_out.len()];
    let h = 1e-3;
    let mut step = |k: usize| {
        let t = k as f64 * h;
        // SAFETY: live instances of the right types; the slices outlive the calls.
        unsafe {
            assert_eq!(api::get_real::<PlantFmu>(pc, p_out.as_ptr(), p_out.len(), state.as_mut_ptr()), 0);
            assert_eq!(api::set_real::<ControllerFmu>(cc, c_in.as_ptr(), c_in.len(), state.as_ptr()), 0);
            assert_eq!(api::get_real::<ControllerFmu>(cc, c_out.as_ptr(), c_out.len(), cmd.as_mut_ptr()), 0);
            assert_eq!(api::set_real::<PlantFmu>(pc, p_in.as_ptr(), p_in.len(), cmd.as_ptr()), 0);
            assert_eq!(api::do_step::<ControllerFmu>(cc, t, h, 1), 0);
            assert_eq!(api::do_step::<PlantFmu>(pc, t, h, 1), 0);
        }
    };
    step(0);
    COUNTING.with(|c| c.set(true));
    for k in 1..500 {
        step(k);
    }
    COUNTING.with(|c| c.set(false));
    let n = COUNT.with(|n| n.get());
    // the loop really closed: the plant hovers near its start under the controller
    assert!(cmd[0] > 400.0 && cmd[0] < 700.0, "thrust {}", cmd[0]);
    // SAFETY: created above, freed once each.
    unsafe {
        api::free_instance::<PlantFmu>(pc);
        api::free_instance::<ControllerFmu>(cc);
    }
    assert_eq!(n, 0, "{n} heap allocations in 499 co-simulation steps");
}
