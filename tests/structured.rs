//! Structured hostile input (tests/common/headers.rs): thousands of
//! generated files per reader whose size and offset fields are honest or
//! hostile. Each must be read to exactly the voxels written where the header
//! says, or refused in one line within a second — never a panic, a hang, a
//! valid file refused, or wrong voxels with success. The fuzz target
//! `headers` runs the same generator on libFuzzer's bytes.

mod common;
#[path = "common/headers.rs"]
mod headers;

use std::collections::BTreeMap;

/// SplitMix64: a seeded byte stream for the generator.
fn stream(seed: u64, len: usize) -> Vec<u8> {
    let mut s = seed;
    (0..len / 8)
        .flat_map(|_| {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            (z ^ (z >> 31)).to_le_bytes()
        })
        .collect()
}

/// 4000 cases: every format sees both outcomes many times (roughly half
/// of all cases are hostile by construction), and none misbehaves.
#[test]
fn generated_headers_are_read_exactly_or_refused() {
    let dir = common::scratch_in("structured", "cases");
    std::fs::create_dir_all(&dir).unwrap();
    let mut outcomes: BTreeMap<String, [u32; 2]> = BTreeMap::new();
    let mut failures = Vec::new();
    for seed in 0..4000u64 {
        let bytes = stream(seed, 256);
        let case = headers::case(&mut headers::Choices(&bytes));
        let format = case.what.split(' ').next().unwrap_or("").to_string();
        match case.check(&dir) {
            Ok(read) => outcomes.entry(format).or_default()[read as usize] += 1,
            Err(why) => failures.push(format!("seed {seed}: {}: {why}", case.what)),
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures[..failures.len().min(20)].join("\n")
    );
    assert_eq!(outcomes.len(), 5, "{outcomes:?}");
    for (format, [refused, read]) in &outcomes {
        assert!(
            *refused >= 100 && *read >= 100,
            "{format}: {refused} refused, {read} read"
        );
    }
}
