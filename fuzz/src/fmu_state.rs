//! Target `fmu_state`: `fmi2DeSerializeFMUstate` + `fmi2SetFMUstate` of each FMU.
//!
//! Input: byte 0 picks the FMU, byte 1 the form of the rest: even, a whole serialized state
//! as an importer would hand it back; odd, the payload only, which [`wrap`] puts behind this
//! FMU's header and checksum (so the fuzzer reaches the payload's reader past the checksum).
//!
//! Rules: no panic and no fmi2Fatal; every non-OK status has a log message; a state that is
//! accepted gives finite Reals with fmi2OK, before and after a step from its time; and
//! serializing what was restored is a fixed point (restoring that again serializes the same).

use crate::sequence::{callbacks, messages};
use fmi_export::fmi_sys::fmi2::*;
use fmi_export::model_description::{fnv1a, VarType};
use fmi_export::{api, FmuModel};
use std::ffi::CString;

/// A running instance of `M` (initialized, one step taken) and its Real references.
pub struct Running<M: FmuModel> {
    pub c: fmi2Component,
    reals: Vec<u32>,
    _cb: Box<fmi2CallbackFunctions>,
    _m: std::marker::PhantomData<M>,
}

impl<M: FmuModel> Running<M> {
    pub fn new() -> Running<M> {
        let cb = Box::new(callbacks());
        let d = M::description();
        let name = CString::new("state").unwrap();
        let guid = CString::new(d.guid.clone()).unwrap();
        // SAFETY: valid strings; the callbacks live in the box as long as the instance.
        let c = unsafe { api::instantiate::<M>(name.as_ptr(), fmi2Type_fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), &*cb, 0, 0) };
        assert!(!c.is_null(), "fmi2Instantiate failed");
        let reals = d.table.vars.iter().filter(|v| v.ty == VarType::Real).map(|v| v.vr).collect();
        let r = Running { c, reals, _cb: cb, _m: std::marker::PhantomData };
        // SAFETY: a live instance.
        unsafe {
            let st = api::setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0)
                .max(api::enter_initialization_mode::<M>(c))
                .max(api::exit_initialization_mode::<M>(c))
                .max(api::do_step::<M>(c, 0.0, 1e-3, 1));
            assert_eq!(st, fmi2Status_fmi2OK, "{}: the default start failed", d.info.model_name);
        }
        r
    }

    /// The current state, serialized.
    pub fn serialize(&self) -> Vec<u8> {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        let mut size = 0usize;
        // SAFETY: a live instance; the state is freed before returning.
        unsafe {
            assert_eq!(api::get_fmu_state::<M>(self.c, &mut s), fmi2Status_fmi2OK);
            assert_eq!(api::serialized_fmu_state_size::<M>(self.c, s, &mut size), fmi2Status_fmi2OK);
            let mut buf = vec![0u8; size];
            assert_eq!(api::serialize_fmu_state::<M>(self.c, s, buf.as_mut_ptr() as *mut fmi2Byte, size), fmi2Status_fmi2OK);
            api::free_fmu_state::<M>(self.c, &mut s);
            buf
        }
    }

    /// Deserializes `bytes` and sets the state; the status of the first call that was not OK.
    pub fn restore(&self, bytes: &[u8]) -> fmi2Status {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: a live instance; `bytes` outlives the call; the state is freed.
        unsafe {
            let st = api::deserialize_fmu_state::<M>(self.c, bytes.as_ptr() as *const fmi2Byte, bytes.len(), &mut s);
            if st != fmi2Status_fmi2OK {
                return st;
            }
            let st = api::set_fmu_state::<M>(self.c, s);
            api::free_fmu_state::<M>(self.c, &mut s);
            st
        }
    }

    /// Reads every Real; with fmi2OK each must be finite. The status (an input the state
    /// holds may be refused when the outputs are evaluated, as after a set).
    pub fn check_reals(&self, when: &str) -> fmi2Status {
        let mut out = vec![0.0; self.reals.len()];
        let before = messages();
        // SAFETY: a live instance, buffers of the right length.
        let st = unsafe { api::get_real::<M>(self.c, self.reals.as_ptr(), out.len(), out.as_mut_ptr()) };
        check_status(st, before, &format!("fmi2GetReal {when}"));
        if st == fmi2Status_fmi2OK {
            if let Some(i) = out.iter().position(|x| !x.is_finite()) {
                let name = &M::description().table.get(self.reals[i]).unwrap().name;
                panic!("{when}: '{name}' = {} with fmi2OK", out[i]);
            }
        }
        st
    }
}

impl<M: FmuModel> Default for Running<M> {
    fn default() -> Self {
        Self::new()
    }
}

impl<M: FmuModel> Drop for Running<M> {
    fn drop(&mut self) {
        // SAFETY: freed once.
        unsafe { api::free_instance::<M>(self.c) }
    }
}

fn check_status(st: fmi2Status, before: usize, what: &str) {
    assert!(st != fmi2Status_fmi2Fatal, "{what}: fmi2Fatal");
    assert!(st == fmi2Status_fmi2OK || messages() > before, "{what}: status {st} without a log message");
}

/// The payload of a serialized state of `M` and where it starts, as the FMI layer reads it
/// (`Instance::check_state`: header, version, GUID, checksum); `None` if it is not one.
fn payload_span<M: FmuModel>(state: &[u8]) -> Option<(usize, &[u8])> {
    let p = fmi_export::Instance::<M>::check_state(state).ok()?;
    Some((p.as_ptr() as usize - state.as_ptr() as usize, p))
}

/// `payload` behind the header of `genuine` (a state of `M`), with its length and checksum.
pub fn wrap<M: FmuModel>(genuine: &[u8], payload: &[u8]) -> Vec<u8> {
    let (start, _) = payload_span::<M>(genuine).expect("a serialized state");
    let mut out = genuine[..start - 8].to_vec();
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    out.extend_from_slice(&fnv1a(payload, 0).to_le_bytes());
    out
}

/// The payload of a serialized state of `M` (for the corpus's payload-only seeds).
pub fn payload<M: FmuModel>(state: &[u8]) -> &[u8] {
    payload_span::<M>(state).expect("a serialized state").1
}

fn check_model<M: FmuModel>(form: u8, rest: &[u8]) {
    let fmu = Running::<M>::new();
    let genuine = fmu.serialize();
    let bytes = if form.is_multiple_of(2) { rest.to_vec() } else { wrap::<M>(&genuine, rest) };
    let before = messages();
    let st = fmu.restore(&bytes);
    check_status(st, before, "fmi2DeSerializeFMUstate + fmi2SetFMUstate");
    if st != fmi2Status_fmi2OK {
        return;
    }
    if fmu.check_reals("after the restore") != fmi2Status_fmi2OK {
        return;
    }
    let again = fmu.serialize();
    assert_eq!(fmu.restore(&again), fmi2Status_fmi2OK, "restoring a state just serialized");
    assert!(fmu.serialize() == again, "serializing a restored state is not a fixed point");
    // a step from the restored time (the payload's second field, after the phase byte)
    let time = payload_span::<M>(&again).and_then(|(_, p)| p.get(1..9)).map(|b| f64::from_le_bytes(b.try_into().unwrap()));
    let before = messages();
    // SAFETY: a live instance.
    let st = unsafe { api::do_step::<M>(fmu.c, time.unwrap_or(0.0), 1e-3, 1) };
    check_status(st, before, "fmi2DoStep after the restore");
    if st == fmi2Status_fmi2OK {
        fmu.check_reals("after a step from the restored state");
    }
}

pub fn check(data: &[u8]) {
    let (Some(&model), Some(&form)) = (data.first(), data.get(1)) else { return };
    let rest = &data[2..];
    match model as usize % crate::models::MODELS.len() {
        0 => check_model::<fmu_plant::PlantFmu>(form, rest),
        1 => check_model::<fmu_controller::ControllerFmu>(form, rest),
        2 => check_model::<fmu_trajectory::TrajectoryFmu>(form, rest),
        _ => check_model::<fmu_wrench::WrenchSource>(form, rest),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The payload-only form reaches the payload: a real state's payload wrapped again is
    /// that state, byte for byte, and the FMU restores it.
    #[test]
    fn a_wrapped_payload_is_the_state_it_came_from() {
        let fmu = Running::<fmu_wrench::WrenchSource>::new();
        let s = fmu.serialize();
        assert_eq!(wrap::<fmu_wrench::WrenchSource>(&s, payload::<fmu_wrench::WrenchSource>(&s)), s);
        assert_eq!(fmu.restore(&s), fmi2Status_fmi2OK);
    }
}
