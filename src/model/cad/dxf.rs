//! DXF drawings: the model space's entities (converted by [`super::dxf_entities`], blocks
//! expanded by [`super::dxf_walk`]) become pieces, in the units of the header's
//! `$INSUNITS`.

use ::dxf::enums::Units;

use super::outline::Drawing;

/// The unit label of `$INSUNITS`, `None` when the drawing is unitless.
fn unit_name(u: Units) -> Option<&'static str> {
    Some(match u {
        Units::Unitless => return None,
        Units::Inches => "in",
        Units::Feet => "ft",
        Units::Miles => "mi",
        Units::Millimeters => "mm",
        Units::Centimeters => "cm",
        Units::Meters => "m",
        Units::Kilometers => "km",
        Units::Microinches => "uin",
        Units::Mils => "mil",
        Units::Yards => "yd",
        Units::Angstroms => "angstrom",
        Units::Nanometers => "nm",
        Units::Microns => "um",
        Units::Decimeters => "dm",
        Units::Decameters => "dam",
        Units::Hectometers => "hm",
        Units::Gigameters => "Gm",
        Units::AstronomicalUnits => "au",
        Units::LightYears => "ly",
        Units::Parsecs => "pc",
        Units::USSurveyFeet => "ft (US survey)",
        Units::USSurveyInch => "in (US survey)",
        Units::USSurveyYard => "yd (US survey)",
        Units::USSurveyMile => "mi (US survey)",
    })
}

/// Reads a DXF drawing's model space: its entities, the blocks its INSERTs reference
/// (expanded: [`super::dxf_walk`]), HATCH boundaries (used when nothing else is drawn) and
/// the units (`units`: the override of a unitless drawing).
pub(crate) fn read(
    bytes: &[u8],
    layer: Option<&str>,
    units_override: Option<&str>,
) -> Result<Drawing, String> {
    check_memory(bytes, crate::model::grid::available_memory() / 4 * 3)?;
    let d = ::dxf::Drawing::load(&mut &bytes[..]).map_err(|e| format!("not a DXF drawing: {e}"))?;
    let mut warnings = Vec::new();
    let units = match (unit_name(d.header.default_drawing_units), units_override) {
        (Some(u), None) => u.to_string(),
        (Some(u), Some(o)) if o == u => u.to_string(),
        (Some(u), Some(o)) => {
            return Err(format!(
                "the drawing's units are {u} ($INSUNITS); the units override ({o}) applies only to unitless drawings"
            ))
        }
        (None, Some(o)) => o.to_string(),
        (None, None) if raw_insunits(bytes).is_some_and(|c| c != 0) => {
            let code = raw_insunits(bytes).unwrap_or(0);
            warnings.push(format!(
                "the drawing's $INSUNITS {code} is not a DXF unit code (0 to 24): the coordinates are used as drawn, unitless (give the units with --units)"
            ));
            "unitless".to_string()
        }
        (None, None) => {
            warnings.push(
                "the drawing has no units ($INSUNITS is 0, unitless): the coordinates are used as drawn (give the units with --units)"
                    .to_string(),
            );
            "unitless".to_string()
        }
    };
    let raw = super::dxf_raw::scan(bytes);
    let mut walk = super::dxf_walk::Walk::new(&d, &raw, layer);
    walk.model_space(&d)?;
    walk.finish(layer, warnings)
        .map(|(pieces, warnings)| Drawing {
            pieces,
            units,
            warnings,
        })
}

/// The value of `$INSUNITS` as written in a text DXF's header (the `dxf` crate reads a
/// code it does not know as 0, unitless); None when the header has none or the file is
/// binary.
fn raw_insunits(bytes: &[u8]) -> Option<i64> {
    let text = std::str::from_utf8(bytes.get(..bytes.len().min(1 << 20))?).ok()?;
    let mut lines = text.lines().map(str::trim);
    while let Some(l) = lines.next() {
        if l == "$INSUNITS" {
            // Group code 70, then the value.
            let (code, value) = (lines.next()?, lines.next()?);
            return (code == "70").then(|| value.parse().ok()).flatten();
        }
        if l == "ENTITIES" {
            return None;
        }
    }
    None
}

/// Bytes the `dxf` crate and the pieces take per entity read: the crate's entity (408
/// bytes), its vector's growth (up to twice that while it doubles), its strings and the
/// piece made of it, rounded up from the peak resident memory of 9.6 M bare LINEs.
const BYTES_PER_ENTITY: u64 = 1_200;

/// The fewest bytes one entity takes in a binary DXF (a group code and a value).
const MIN_BINARY_ENTITY_BYTES: u64 = 16;

/// Refuses a drawing whose entities would not fit in `usable` bytes, before it is
/// parsed: a 64 MiB file of 9.6 M bare LINEs aborted the process on an allocation of 6.8
/// GB. The entities are counted as the text's group-code-0 records (a linear scan), or
/// bounded by the size of a binary file.
fn check_memory(bytes: &[u8], usable: u64) -> Result<(), String> {
    let count = if bytes.starts_with(b"AutoCAD Binary DXF") {
        bytes.len() as u64 / MIN_BINARY_ENTITY_BYTES
    } else {
        count_records(bytes)
    };
    let needed = count.saturating_mul(BYTES_PER_ENTITY);
    if needed > usable {
        return Err(format!(
            "the drawing's {} entities need about {} MiB to read, {} MiB available (three quarters of the free memory, within the process's limits)",
            super::nesting::thousands(count as usize),
            needed.div_ceil(1 << 20),
            usable >> 20
        ));
    }
    Ok(())
}

/// The group-code-0 records of a text DXF (entities, and the few section and table
/// markers): the code lines, every other line, that read 0.
fn count_records(bytes: &[u8]) -> u64 {
    let mut count = 0;
    for (k, line) in bytes.split(|&b| b == b'\n').enumerate() {
        if k.is_multiple_of(2) && line.trim_ascii() == b"0" {
            count += 1;
        }
    }
    count
}
