//! The PLY reader on mutated files and on headers declaring any element count: it never panics,
//! never reserves memory for vertices the text does not hold, and what it reads is the declared
//! number of vertices.

use arbitrary::Unstructured;

use super::{CaseError, FuzzTarget, TargetSpec, ensure};
use crate::mutate::{f32_any, mutate_text, number_text};

pub(super) const SPEC: TargetSpec = TargetSpec {
    name: "ply",
    about: "camera::ply::parse_ply on mutated files and hostile element counts",
    build: || Box::new(Ply),
    test_cases: 4000,
};

const BASE: &str = "ply\nformat ascii 1.0\ncomment world-frame object cloud (m)\n\
element vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\n\
element face 1\nproperty list uchar int vertex_indices\nend_header\n\
0.4 0 0.02 1\n0.41 0.01 0.02 0\n-0.0 1e-7 3.4028235e38 0\n0.1 0.2 0.3 0\n3 0 1 2\n";

struct Ply;

impl FuzzTarget for Ply {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let text = match u.int_in_range(0..=3u8)? {
            0 | 1 => mutate_text(u, BASE)?,
            2 => {
                let count = if u.ratio(1, 2)? {
                    number_text(u)?
                } else {
                    u.int_in_range(0..=64u32)?.to_string()
                };
                let mut t = format!(
                    "ply\nformat ascii 1.0\nelement {} {count}\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
                    u.choose(&["vertex", "face", "edge"])?
                );
                for _ in 0..u.int_in_range(0..=64u32)? {
                    t.push_str(&format!(
                        "{} {} {}\n",
                        f32_any(u)?,
                        f32_any(u)?,
                        f32_any(u)?
                    ));
                }
                t
            }
            _ => u.arbitrary::<String>()?,
        };
        if let Ok(points) = camera::ply::parse_ply(&text) {
            let declared: usize = text
                .lines()
                .take_while(|l| l.trim() != "end_header")
                .filter_map(|l| match l.split_whitespace().collect::<Vec<_>>()[..] {
                    ["element", "vertex", count] => count.parse::<usize>().ok(),
                    _ => None,
                })
                .sum();
            ensure(points.len() == declared, || {
                let header: String = text.chars().take(400).collect();
                format!(
                    "read {} vertices, the header declares {declared}: {header:?}",
                    points.len()
                )
            })?;
        }
        Ok(())
    }
}
