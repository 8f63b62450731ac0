//! Structure-aware input makers: mutations of a valid example (text or bytes) and numbers that
//! sit on the edges (NaN, infinities, the largest and smallest, sizes that overflow).

use arbitrary::{Result, Unstructured};

/// Numbers as text that have broken parsers before: out of `f64` range, not finite, huge
/// integers, negative zero, denormals, sizes past `u32`/`u64`.
pub const EDGE_NUMBERS: &[&str] = &[
    "0",
    "-0",
    "1e400",
    "-1e400",
    "1e-400",
    "NaN",
    "Infinity",
    "-Infinity",
    "inf",
    "nan",
    "1.7976931348623157e308",
    "-1.7976931348623157e308",
    "5e-324",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "-1",
    "1e9",
    "1e-9",
    "0.0000001",
    "99999999999999999999999999999999",
    "1e",
    "--1",
    "0x10",
    "1_000",
];

/// Tokens of the formats under test, spliced in at random places.
const TOKENS: &[&str] = &[
    "{",
    "}",
    "[",
    "]",
    "(",
    ")",
    ",",
    ":",
    "=",
    "\"",
    "'",
    "\n",
    " ",
    "\\",
    "<",
    ">",
    "/>",
    "</",
    "\"id\"",
    "null",
    "true",
    "false",
    "[[",
    "]]",
    "end_header",
    "element",
    "property",
    "vertex",
    "<joint",
    "<link",
    "name=\"",
    "xyz=\"",
    "rpy=\"",
    "\u{0}",
    "\u{feff}",
    "é",
    "\u{1F916}",
];

/// An edge number or an arbitrary `f64`, as text.
pub fn number_text(u: &mut Unstructured<'_>) -> Result<String> {
    Ok(if u.ratio(2, 3)? {
        u.choose(EDGE_NUMBERS)?.to_string()
    } else {
        let v = f64_any(u)?;
        format!("{v:?}")
    })
}

/// Any `f64`: mostly ordinary magnitudes, often an edge (NaN, ±inf, ±max, ±0, subnormal).
pub fn f64_any(u: &mut Unstructured<'_>) -> Result<f64> {
    Ok(match u.int_in_range(0..=9u8)? {
        0 => *u.choose(&[
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            -0.0,
            0.0,
            5e-324,
            1e300,
        ])?,
        1 => f64::from_bits(u.arbitrary()?),
        _ => f64_finite(u)?,
    })
}

/// A finite `f64`: mostly within a few metres, sometimes far out or tiny.
pub fn f64_finite(u: &mut Unstructured<'_>) -> Result<f64> {
    let unit = f64::from(u.int_in_range(-1_000_000..=1_000_000i32)?) / 1_000_000.0;
    Ok(match u.int_in_range(0..=9u8)? {
        0 => unit * 1e30,
        1 => unit * 1e-30,
        2 => *u.choose(&[0.0, -0.0, 1.0, -1.0, f64::MAX, f64::MIN, f64::EPSILON])?,
        3 => unit * 1000.0,
        _ => unit,
    })
}

/// Any `f32` (NaN, infinities and subnormals included).
pub fn f32_any(u: &mut Unstructured<'_>) -> Result<f32> {
    Ok(match u.int_in_range(0..=7u8)? {
        0 => f32::from_bits(u.arbitrary()?),
        1 => *u.choose(&[
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            f32::MIN,
        ])?,
        _ => f64_finite(u)? as f32,
    })
}

/// A `u32` that is often 0, 1, a small count, or near the type's top.
pub fn u32_edge(u: &mut Unstructured<'_>) -> Result<u32> {
    Ok(match u.int_in_range(0..=5u8)? {
        0 => *u.choose(&[0, 1, 2, 7, 8, 99, 100, 101, 127, 128, 129, 1024, 1025])?,
        1 => *u.choose(&[u32::MAX, u32::MAX - 1, 1 << 31, 1 << 16])?,
        2 => u.arbitrary()?,
        _ => u.int_in_range(0..=200)?,
    })
}

/// `base` with one to eight text mutations: numbers swapped for edge numbers, tokens spliced
/// in, spans deleted or repeated, the end cut off.
pub fn mutate_text(u: &mut Unstructured<'_>, base: &str) -> Result<String> {
    let mut text = base.to_string();
    let n = u.int_in_range(1..=8u8)?;
    for _ in 0..n {
        if text.is_empty() {
            text.push_str(u.choose(TOKENS)?);
            continue;
        }
        let at = char_boundary(&text, u.choose_index(text.len() + 1)?);
        match u.int_in_range(0..=7u8)? {
            0 | 1 => replace_number(u, &mut text)?,
            2 => {
                let token = u.choose(TOKENS)?;
                text.insert_str(at, token);
            }
            3 => {
                let end = char_boundary(&text, at + u.int_in_range(1..=64usize)?);
                text.replace_range(at..end, "");
            }
            4 => {
                let end = char_boundary(&text, at + u.int_in_range(1..=256usize)?);
                let span = text[at..end].to_string();
                let times = u.int_in_range(1..=4usize)?;
                text.insert_str(end, &span.repeat(times));
            }
            5 => text.truncate(at),
            6 => {
                let s: String = u.arbitrary()?;
                text.insert_str(at, &s);
            }
            _ => {
                let number = number_text(u)?;
                text.insert_str(at, &number);
            }
        }
    }
    Ok(text)
}

/// Replaces one number of `text` (a run of digits, signs, dots and exponents) by another.
fn replace_number(u: &mut Unstructured<'_>, text: &mut String) -> Result<()> {
    let spans = number_spans(text);
    if spans.is_empty() {
        return Ok(());
    }
    let (a, b) = *u.choose(&spans)?;
    let with = number_text(u)?;
    text.replace_range(a..b, &with);
    Ok(())
}

/// Byte spans of the numbers in `text` (at most the first 4096).
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() && spans.len() < 4096 {
        let starts = bytes[i].is_ascii_digit()
            || (bytes[i] == b'-' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit));
        if !starts {
            i += 1;
            continue;
        }
        let a = i;
        i += 1;
        while i < bytes.len()
            && (bytes[i].is_ascii_digit() || matches!(bytes[i], b'.' | b'e' | b'E' | b'-' | b'+'))
        {
            i += 1;
        }
        spans.push((a, i));
    }
    spans
}

fn char_boundary(text: &str, mut at: usize) -> usize {
    at = at.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    at
}

/// `base` with one to eight byte mutations: bits flipped, bytes and 2/4/8-byte little-endian
/// fields overwritten with edge values (sizes, counts and offsets of binary headers), spans
/// deleted or repeated, the end cut off.
pub fn mutate_bytes(u: &mut Unstructured<'_>, base: &[u8]) -> Result<Vec<u8>> {
    let mut bytes = base.to_vec();
    let n = u.int_in_range(1..=8u8)?;
    for _ in 0..n {
        if bytes.is_empty() {
            bytes.push(u.arbitrary()?);
            continue;
        }
        let at = u.choose_index(bytes.len())?;
        match u.int_in_range(0..=7u8)? {
            0 => bytes[at] ^= 1 << u.int_in_range(0..=7u8)?,
            1 => bytes[at] = *u.choose(&[0, 1, 0x7f, 0x80, 0xfe, 0xff])?,
            2 | 3 => {
                let width = *u.choose(&[2usize, 4, 8])?;
                let value: u64 = match u.int_in_range(0..=3u8)? {
                    0 => u64::MAX,
                    1 => *u.choose(&[
                        u32::MAX as u64,
                        u32::MAX as u64 + 1,
                        i64::MAX as u64,
                        1 << 40,
                        1 << 31,
                        0xffff,
                    ])?,
                    2 => u.int_in_range(0..=1024)?,
                    _ => u.arbitrary()?,
                };
                let end = (at + width).min(bytes.len());
                bytes[at..end].copy_from_slice(&value.to_le_bytes()[..end - at]);
            }
            4 => {
                let end = (at + u.int_in_range(1..=64usize)?).min(bytes.len());
                bytes.drain(at..end);
            }
            5 => {
                let end = (at + u.int_in_range(1..=64usize)?).min(bytes.len());
                let span = bytes[at..end].to_vec();
                bytes.splice(end..end, span);
            }
            6 => bytes.truncate(at),
            _ => {
                let extra: Vec<u8> = u.arbitrary()?;
                bytes.splice(at..at, extra);
            }
        }
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutations_change_the_text_and_keep_it_valid_utf8() {
        let base = r#"{"a": [1.5, -2, 3e4], "b": "x"}"#;
        let data: Vec<u8> = (0..4096u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
            .collect();
        let mut u = Unstructured::new(&data);
        let mut changed = 0;
        for _ in 0..50 {
            let t = mutate_text(&mut u, base).unwrap();
            changed += usize::from(t != base);
        }
        assert!(changed > 40, "{changed} of 50 changed");
        assert_eq!(number_spans("x 12 -3.5e2 y"), vec![(2, 4), (5, 11)]);
    }
}
