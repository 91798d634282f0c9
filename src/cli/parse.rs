//! Value parsers for the command line's options: each checks its range
//! (finite, positive, within limits) and says what it expected.

use crate::render::bricks::MAX_BRICK_EDGE;
use crate::render::Brick;
use crate::volume::{Component, DType, NanPolicy};

/// `--light`: the headlight, or a direction toward a directional light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    Headlight,
    Toward([f64; 3]),
}

pub(super) fn parse_light(s: &str) -> Result<Light, String> {
    if s == "headlight" {
        return Ok(Light::Headlight);
    }
    numbers::<3>(s, ',')
        .map(Light::Toward)
        .map_err(|_| format!("--light '{s}' must be headlight or X,Y,Z"))
}

pub(super) fn finite_f64(s: &str) -> Result<f64, String> {
    numbers::<1>(s, ',').map(|[v]| v)
}

pub(super) fn tolerance(s: &str) -> Result<f64, String> {
    let e = finite_f64(s)?;
    super::tolerance::check(e).map_err(|why| why.to_string())?;
    Ok(e)
}

pub(super) fn finite_f32(s: &str) -> Result<f32, String> {
    finite_f64(s).and_then(|v| {
        let v = v as f32;
        v.is_finite()
            .then_some(v)
            .ok_or_else(|| format!("'{s}' is not a finite number"))
    })
}

pub(super) fn parse_dtype(s: &str) -> Result<DType, String> {
    DType::parse(s).ok_or_else(|| format!("unknown --dtype '{s}' (u8 i8 u16 i16 u32 i32 f32 f64)"))
}

pub(super) fn parse_component(s: &str) -> Result<Component, String> {
    Component::parse(s).ok_or_else(|| format!("--component '{s}': expected a number or magnitude"))
}

pub(super) fn parse_nan(s: &str) -> Result<NanPolicy, String> {
    NanPolicy::parse(s)
        .ok_or_else(|| format!("--nan '{s}': expected reject, zero, min or a finite number"))
}

fn numbers<const N: usize>(s: &str, sep: char) -> Result<[f64; N], String> {
    let parts: Vec<&str> = s.split(sep).collect();
    if parts.len() != N {
        return Err(format!(
            "expected {N} values separated by '{sep}', got '{s}'"
        ));
    }
    let mut out = [0.0; N];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = p
            .trim()
            .parse::<f64>()
            .map_err(|_| format!("'{p}' is not a number"))?;
        if !o.is_finite() {
            return Err(format!("'{p}' is not finite"));
        }
    }
    Ok(out)
}

pub(super) fn parse_f64x3(s: &str) -> Result<[f64; 3], String> {
    numbers::<3>(s, ',')
}

/// `--window LO,HI` with HI > LO.
pub(super) fn parse_window(s: &str) -> Result<[f64; 2], String> {
    let [lo, hi] = parse_f64x2(s)?;
    if hi <= lo {
        return Err(format!("--window {lo},{hi}: HI must exceed LO"));
    }
    Ok([lo, hi])
}

/// X0,X1,Y0,Y1,Z0,Z1 to the box [lo, hi].
pub(super) fn parse_crop(s: &str) -> Result<[[f64; 3]; 2], String> {
    let v = numbers::<6>(s, ',')?;
    if (0..3).any(|a| v[2 * a] >= v[2 * a + 1]) {
        return Err(format!(
            "--crop {s}: each axis needs LO < HI (X0,X1,Y0,Y1,Z0,Z1)"
        ));
    }
    Ok([[v[0], v[2], v[4]], [v[1], v[3], v[5]]])
}

/// CENTRE,WIDTH to LO,HI.
pub(super) fn parse_level(s: &str) -> Result<[f64; 2], String> {
    let [centre, width] = parse_f64x2(s)?;
    if width <= 0.0 {
        return Err(format!("--level {centre},{width}: WIDTH must be positive"));
    }
    Ok([centre - width / 2.0, centre + width / 2.0])
}

pub(super) fn parse_f64x2(s: &str) -> Result<[f64; 2], String> {
    numbers::<2>(s, ',')
}

pub(super) fn parse_u32x3(s: &str) -> Result<[u32; 3], String> {
    let v = numbers::<3>(s, ',')?;
    if v.iter()
        .any(|x| *x < 0.0 || x.fract() != 0.0 || *x > u32::MAX as f64)
    {
        return Err(format!("dims '{s}' must be whole non-negative numbers"));
    }
    Ok(v.map(|x| x as u32))
}

pub(super) fn parse_brick(s: &str) -> Result<Brick, String> {
    let brick = if s.contains(',') {
        Brick::Voxels(parse_u32x3(s).map_err(|_| format!("brick '{s}' must be X,Y,Z voxels"))?)
    } else {
        Brick::Cubic(
            s.trim()
                .parse()
                .map_err(|_| format!("brick '{s}' must be 4, 8, 16 or X,Y,Z"))?,
        )
    };
    if !brick.is_valid() {
        return Err(format!(
            "brick '{s}': 4, 8 or 16 along the finest axis, or X,Y,Z edges of 1 to {MAX_BRICK_EDGE}"
        ));
    }
    Ok(brick)
}

pub(super) fn parse_size(s: &str) -> Result<(Option<u32>, Option<u32>), String> {
    let bad = || format!("size '{s}' must be WxH, Wx or xH with whole positive numbers");
    let lower = s.to_lowercase();
    let (w, h) = lower.split_once('x').ok_or_else(bad)?;
    let side = |t: &str| match t.trim() {
        "" => Ok(None),
        t => t
            .parse::<u32>()
            .ok()
            .filter(|&n| n >= 1)
            .map(Some)
            .ok_or_else(bad),
    };
    match (side(w)?, side(h)?) {
        (None, None) => Err(bad()),
        size => Ok(size),
    }
}

/// A byte count: digits with an optional unit, K/M/G/T (powers of 1024,
/// with or without "iB" or "B"): 256MiB, 2G, 65536.
pub fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let digits = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
    let (number, unit) = t.split_at(digits);
    let shift = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 0,
        "k" | "kb" | "kib" => 10,
        "m" | "mb" | "mib" => 20,
        "g" | "gb" | "gib" => 30,
        "t" | "tb" | "tib" => 40,
        _ => {
            return Err(format!(
                "{s:?}: a size is digits and K, M, G or T (e.g. 256MiB)"
            ))
        }
    };
    let n: u64 = number
        .parse()
        .map_err(|_| format!("{s:?}: a size is digits and K, M, G or T (e.g. 256MiB)"))?;
    n.checked_mul(1 << shift)
        .filter(|&b| b > 0)
        .ok_or_else(|| format!("{s:?}: a size must be 1 byte to 16 EiB"))
}
