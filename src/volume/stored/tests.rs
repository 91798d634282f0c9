use super::{layers_per_read, spans, LAYER_ELEMENTS, READ_ELEMENTS};

/// Layers are read as many at a time as LAYER_ELEMENTS (2^23) holds:
/// 8 of 1024², one of a layer past it, never more than the volume has.
#[test]
fn layers_are_read_a_bounded_number_at_a_time() {
    assert_eq!(LAYER_ELEMENTS, 1 << 23);
    assert_eq!(layers_per_read(1 << 20, 100), 8);
    assert_eq!(layers_per_read(1 << 24, 100), 1);
    assert_eq!(layers_per_read(3, 5), 5);
}

/// A run longer than a read is cut at every [`READ_ELEMENTS`], each piece
/// its own span (two pieces together would exceed one read).
#[test]
fn a_long_run_is_read_in_pieces() {
    let r = READ_ELEMENTS;
    assert_eq!(
        spans(&[(7, 2 * r + 5)]),
        vec![
            (7, vec![(7, r)]),
            (7 + r, vec![(7 + r, r)]),
            (7 + 2 * r, vec![(7 + 2 * r, 5)])
        ]
    );
}

/// Runs far into the file, 100 elements apart, share a span: a run's
/// end is its start plus its count, and a span's length a difference of
/// ends. A start times a count (100 200 · 100 ≈ 10^7, past a read's 2^22
/// and past the next start) would split them. The last run starts 1125
/// past the second's end, a gap wider than 1024: a span of its own.
#[test]
fn near_runs_far_into_the_file_share_a_span() {
    let runs = [(100_000, 100), (100_200, 100), (101_425, 1)];
    assert_eq!(
        spans(&runs),
        vec![
            (100_000, vec![(100_000, 100), (100_200, 100)]),
            (101_425, vec![(101_425, 1)])
        ]
    );
}
