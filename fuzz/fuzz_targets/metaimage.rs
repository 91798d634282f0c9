#![no_main]
//! Fuzzes the metaimage reader through `Volume::read` on a `.mha` file.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| voxray_fuzz::read_as("v.mha", data));
