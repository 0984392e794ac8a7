//! Target `call_sequence`: a whole FMI 2.0 call sequence from the fuzzer's bytes
//! ([`crate::sequence::case_from_bytes`]), under the rules of [`crate::sequence`].

use std::time::Duration;

/// The longest a call may take here: ten times the random suite's bound (the targets run
/// with AddressSanitizer and coverage counters, several times slower).
pub const CALL_BOUND: Duration = Duration::from_secs(10);

pub fn check(data: &[u8]) {
    let (model, calls) = crate::sequence::case_from_bytes(data);
    if let Err(e) = crate::models::run(model, &calls, &|_| true, CALL_BOUND) {
        panic!("{} case broke a rule: {e}", crate::models::MODELS[model % crate::models::MODELS.len()]);
    }
}
