//! libFuzzer entry point of [`amfmu_fuzz::fmu_state`] (tools/fuzz.sh builds and runs it).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| amfmu_fuzz::fmu_state::check(data));
