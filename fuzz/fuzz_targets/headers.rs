#![no_main]
//! Fuzzes every reader through generated headers whose size and offset
//! fields are honest or hostile (tests/common/headers.rs).

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| voxray_fuzz::structured(data));
