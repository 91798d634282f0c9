#![no_main]
//! Fuzzes the raw-volume JSON sidecar reader.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| voxray_fuzz::read_sidecar(data));
