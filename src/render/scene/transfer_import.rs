//! Transfer functions people already tuned: 3D Slicer volume-rendering
//! presets (`presets.xml`) and ParaView colour maps (JSON).

use serde_json::Value;

use crate::error::{Error, Result};
use crate::render::transfer::{slicer, TransferFunction};

fn bad(message: impl Into<String>) -> Error {
    Error::TransferFunction(message.into())
}

/// The value of `attribute="…"` inside one XML element's text.
fn attribute<'a>(element: &'a str, attribute: &str) -> Option<&'a str> {
    let key = format!(" {attribute}=\"");
    let start = element.find(&key)? + key.len();
    let end = element[start..].find('"')?;
    Some(&element[start..start + end])
}

/// Slicer's counted lists: "N v1 v2 …" with N values following.
fn counted(text: &str, stride: usize, what: &str) -> Result<Vec<f64>> {
    let mut numbers = text.split_whitespace().map(str::parse::<f64>);
    let count = numbers
        .next()
        .and_then(|n| n.ok())
        .ok_or_else(|| bad(format!("{what}: no count")))? as usize;
    let values: Vec<f64> = numbers
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad(format!("{what}: bad number")))?;
    if values.len() != count || count == 0 || !count.is_multiple_of(stride) {
        return Err(bad(format!(
            "{what}: count {count} does not match {} values",
            values.len()
        )));
    }
    Ok(values)
}

/// One `<VolumeProperty …/>` of a Slicer presets file, by `name` (or the
/// only one). Colour and opacity lists are merged without moving a knot.
pub fn slicer_presets(xml: &str, name: Option<&str>) -> Result<TransferFunction> {
    let elements: Vec<&str> = xml
        .split("<VolumeProperty")
        .skip(1)
        .map(|e| e.split("/>").next().unwrap_or(e))
        .collect();
    let element = match name {
        Some(n) => elements
            .iter()
            .find(|e| attribute(e, "name") == Some(n))
            .ok_or_else(|| {
                let names: Vec<&str> = elements
                    .iter()
                    .filter_map(|e| attribute(e, "name"))
                    .collect();
                bad(format!(
                    "no VolumeProperty named '{n}' (there are: {})",
                    names.join(", ")
                ))
            })?,
        None if elements.len() == 1 => &elements[0],
        None => {
            return Err(bad(format!(
                "{} VolumeProperty entries: pick one with FILE#NAME",
                elements.len()
            )))
        }
    };
    let opacity = counted(
        attribute(element, "scalarOpacity")
            .ok_or_else(|| bad("VolumeProperty lacks scalarOpacity"))?,
        2,
        "scalarOpacity",
    )?;
    let color = counted(
        attribute(element, "colorTransfer")
            .ok_or_else(|| bad("VolumeProperty lacks colorTransfer"))?,
        4,
        "colorTransfer",
    )?;
    Ok(slicer(&opacity, &color))
}

/// A ParaView colour-map JSON (an array of maps, or one): `RGBPoints`
/// (x r g b …) and, if present, opacity `Points` (x a midpoint sharpness …;
/// midpoint and sharpness are not modelled: linear between points). Without
/// opacity Points the map is opaque.
pub fn paraview(text: &str, name: Option<&str>) -> Result<TransferFunction> {
    let json: Value = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
    let maps: Vec<&Value> = match &json {
        Value::Array(a) => a.iter().collect(),
        other => vec![other],
    };
    let map = match name {
        Some(n) => maps
            .iter()
            .find(|m| m["Name"].as_str() == Some(n))
            .ok_or_else(|| bad(format!("no colour map named '{n}'")))?,
        None => maps
            .first()
            .ok_or_else(|| bad("no colour map in the file"))?,
    };
    let numbers = |key: &str| -> Option<Vec<f64>> {
        map[key]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
    };
    let rgb = numbers("RGBPoints").ok_or_else(|| bad("colour map lacks RGBPoints"))?;
    if rgb.is_empty() || rgb.len() % 4 != 0 {
        return Err(bad("RGBPoints must hold x r g b quadruples"));
    }
    let opacity: Vec<f64> = match numbers("Points") {
        Some(p) if !p.is_empty() && p.len() % 4 == 0 => {
            p.chunks(4).flat_map(|c| [c[0], c[1]]).collect()
        }
        Some(_) => {
            return Err(bad(
                "opacity Points must hold x a midpoint sharpness quadruples",
            ))
        }
        None => vec![rgb[0], 1.0, rgb[rgb.len() - 4], 1.0],
    };
    Ok(slicer(&opacity, &rgb))
}
