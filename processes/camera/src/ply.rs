//! PLY export and import of point clouds (ASCII, `x y z` floats).

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use shared_types::messages::Point3f;

use crate::error::CameraError;

/// Writes `points` as an ASCII PLY file with one `vertex` element of float `x y z`.
/// Coordinates are written in the shortest form that reads back to the same `f32`.
pub fn write_ply(path: &Path, points: &[Point3f]) -> std::io::Result<()> {
    let mut text = String::with_capacity(64 + points.len() * 30);
    text.push_str("ply\nformat ascii 1.0\ncomment world-frame object cloud (m)\n");
    // Writing into a String cannot fail.
    let _ = write!(
        text,
        "element vertex {}\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
        points.len()
    );
    for p in points {
        let _ = writeln!(text, "{} {} {}", p.x, p.y, p.z);
    }
    let mut file = std::io::BufWriter::new(std::fs::File::create(path)?);
    file.write_all(text.as_bytes())?;
    file.flush()
}

/// Reads the `x y z` properties of the `vertex` element of an ASCII PLY file (other properties
/// and elements are skipped). Binary PLY is rejected.
pub fn read_ply(path: &Path) -> Result<Vec<Point3f>, CameraError> {
    let text = std::fs::read_to_string(path).map_err(|source| CameraError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_ply(&text).map_err(|(line, reason)| CameraError::Ply {
        path: path.display().to_string(),
        line,
        reason,
    })
}

/// An element declared in the header: name, count, property names.
struct Element {
    name: String,
    count: usize,
    properties: Vec<String>,
}

/// Parses the text of an ASCII PLY file as [`read_ply`] does; an error carries the 1-based line
/// and the reason.
pub fn parse_ply(text: &str) -> Result<Vec<Point3f>, (usize, String)> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    match lines.next() {
        Some((_, "ply")) => {}
        other => {
            return Err((
                1,
                format!(
                    "expected \"ply\", found {:?}",
                    other.map(|o| o.1).unwrap_or("")
                ),
            ));
        }
    }
    let mut elements: Vec<Element> = Vec::new();
    let mut format_seen = false;
    let mut header_end = None;
    for (n, line) in lines.by_ref() {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["format", "ascii", _] => format_seen = true,
            ["format", other, ..] => {
                return Err((n, format!("unsupported format {other:?} (only ascii)")));
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["element", name, count] => {
                let count = count
                    .parse()
                    .map_err(|_| (n, format!("bad element count {count:?}")))?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            ["property", "list", _, _, name] | ["property", _, name] => match elements.last_mut() {
                Some(e) => e.properties.push(name.to_string()),
                None => return Err((n, "property before any element".into())),
            },
            ["end_header"] => {
                header_end = Some(n);
                break;
            }
            _ => return Err((n, format!("unexpected header line {line:?}"))),
        }
    }
    let Some(header_end) = header_end else {
        return Err((text.lines().count(), "missing end_header".into()));
    };
    if !format_seen {
        return Err((header_end, "missing format line".into()));
    }
    let mut points = Vec::new();
    let mut last_line = header_end;
    for e in &elements {
        if e.name != "vertex" {
            for _ in 0..e.count {
                match lines.next() {
                    Some((n, _)) => last_line = n,
                    None => {
                        return Err((last_line, format!("file ends inside element {:?}", e.name)));
                    }
                }
            }
            continue;
        }
        let index = |axis: &str| {
            e.properties
                .iter()
                .position(|p| p == axis)
                .ok_or((header_end, format!("vertex has no property {axis}")))
        };
        let (ix, iy, iz) = (index("x")?, index("y")?, index("z")?);
        // The count is the file's claim; the text bounds what it can back.
        points.reserve(e.count.min(text.len()));
        for _ in 0..e.count {
            let Some((n, line)) = lines.next() else {
                return Err((
                    last_line,
                    format!("expected {} vertices, found {}", e.count, points.len()),
                ));
            };
            last_line = n;
            let values: Vec<&str> = line.split_whitespace().collect();
            let get = |i: usize| -> Result<f32, (usize, String)> {
                let s = values
                    .get(i)
                    .ok_or((n, format!("vertex line has {} values", values.len())))?;
                s.parse::<f32>()
                    .map_err(|_| (n, format!("bad number {s:?}")))
            };
            points.push(Point3f::new(get(ix)?, get(iy)?, get(iz)?));
        }
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_path(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("camera-ply-{}-{name}.ply", std::process::id()))
    }

    #[test]
    fn round_trip_is_exact() {
        let points = vec![
            Point3f::new(0.4, -0.0123456, 0.02),
            Point3f::new(1e-7, 3.4028235e38, -0.0),
            Point3f::new(0.1 + 0.2, -1.0 / 3.0, 12345.678),
        ];
        let path = temp_path("round-trip");
        write_ply(&path, &points).unwrap();
        let back = read_ply(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(back, points);
        let empty = temp_path("empty");
        write_ply(&empty, &[]).unwrap();
        assert!(read_ply(&empty).unwrap().is_empty());
        std::fs::remove_file(&empty).unwrap();
    }

    #[test]
    fn reads_other_layouts() {
        let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float nx\nproperty float z\n\
                    property float y\nproperty float x\nelement face 1\nproperty list uchar int vertex_indices\n\
                    end_header\n9 3 2 1\n9 6 5 4\n3 0 1 1\n";
        let pts = parse_ply(text).unwrap();
        assert_eq!(
            pts,
            vec![Point3f::new(1.0, 2.0, 3.0), Point3f::new(4.0, 5.0, 6.0)]
        );
    }

    /// Issue 14: `element vertex 4000000000000` reserved memory for every claimed vertex before
    /// reading one (an abort, not an error).
    #[test]
    fn a_vertex_count_the_text_cannot_hold_is_an_error_not_an_allocation() {
        for count in ["4000000000000", "18446744073709551615"] {
            let text = format!(
                "ply\nformat ascii 1.0\nelement vertex {count}\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n"
            );
            let (line, reason) = parse_ply(&text).unwrap_err();
            assert_eq!(line, 8);
            assert!(reason.contains("found 1"), "{reason}");
        }
    }

    #[test]
    fn rejects_bad_files() {
        assert!(parse_ply("plx\n").is_err());
        assert!(parse_ply("ply\nformat binary_little_endian 1.0\nend_header\n").is_err());
        assert!(parse_ply("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n").is_err());
        let e = parse_ply(
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 a 3\n",
        );
        assert_eq!(e.unwrap_err().0, 8);
        let missing = read_ply(Path::new("/nonexistent/cloud.ply"));
        assert!(matches!(missing, Err(CameraError::Io { .. })));
    }
}
