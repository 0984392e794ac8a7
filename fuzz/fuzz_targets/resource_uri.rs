//! libFuzzer entry point of [`amfmu_fuzz::resource_uri`] (tools/fuzz.sh builds and runs it).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| amfmu_fuzz::resource_uri::check(data));
