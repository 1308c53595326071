//! Reference triangle meshes from PLY files: `face` polygon lists
//! (fan-triangulated) or `tristrips` (`-1` restarts a strip), ASCII or binary,
//! with per-vertex normals averaged from the faces.
//!
//! The baker's PLY reader skips faces (it reads points), so the quality
//! harness reads meshes itself. The grammar handled is the whole of PLY's
//! header (`format`, `element`, `property`, `property list`, `end_header`;
//! `comment`, `obj_info` and any other keyword line are ignored); every
//! element other than `vertex`, `face` and `tristrips` is parsed and skipped.

use super::QualityError;
use octasplat_bake::io::PlyScalar as Scalar;
use std::path::Path;

/// A triangle mesh in f64 world coordinates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<[f64; 3]>,
    /// Triangles (indices into `positions`); degenerate ones (repeated index) are dropped.
    pub triangles: Vec<[u32; 3]>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

#[derive(Clone, Debug)]
enum Property {
    Scalar(Scalar, String),
    List(Scalar, Scalar, String),
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

/// Reads the values of the body, ASCII tokens or binary bytes.
struct Body<'a> {
    bytes: &'a [u8],
    at: usize,
    enc: Encoding,
}

impl Body<'_> {
    fn next(&mut self, t: Scalar) -> Option<f64> {
        match self.enc {
            Encoding::Ascii => {
                let b = self.bytes;
                while self.at < b.len() && b[self.at].is_ascii_whitespace() {
                    self.at += 1;
                }
                let start = self.at;
                while self.at < b.len() && !b[self.at].is_ascii_whitespace() {
                    self.at += 1;
                }
                if start == self.at {
                    return None;
                }
                std::str::from_utf8(&b[start..self.at]).ok()?.parse().ok()
            }
            Encoding::Little | Encoding::Big => {
                let n = t.size();
                let raw = self.bytes.get(self.at..self.at + n)?;
                self.at += n;
                Some(t.read(raw, self.enc == Encoding::Big))
            }
        }
    }
}

impl Mesh {
    /// Read a PLY mesh. Errors name the file and what is wrong (bad header,
    /// truncated element, index out of range, no faces).
    pub fn read_ply(path: &Path) -> Result<Self, QualityError> {
        let bytes = std::fs::read(path).map_err(|source| QualityError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse_ply(&bytes).map_err(|what| QualityError::Mesh {
            path: path.to_path_buf(),
            what,
        })
    }

    /// Parse PLY bytes (see [`Mesh::read_ply`]); the error says what is wrong.
    pub fn parse_ply(bytes: &[u8]) -> Result<Self, String> {
        let (elements, enc, body_start) = parse_header(bytes)?;
        let mut body = Body {
            bytes: &bytes[body_start..],
            at: 0,
            enc,
        };
        let mut mesh = Mesh::default();
        let mut have_faces = false;
        for el in &elements {
            let is_vertex = el.name == "vertex";
            let is_face = el.name == "face";
            let is_strip = el.name == "tristrips";
            let xyz: [Option<usize>; 3] = ["x", "y", "z"].map(|n| {
                el.props
                    .iter()
                    .position(|p| matches!(p, Property::Scalar(_, name) if name == n))
            });
            if is_vertex && xyz.iter().any(Option::is_none) {
                return Err("the vertex element lacks x, y or z".into());
            }
            let list_idx = el.props.iter().position(
                |p| matches!(p, Property::List(_, _, name) if name == "vertex_indices" || name == "vertex_index"),
            );
            if (is_face || is_strip) && list_idx.is_none() {
                return Err(format!(
                    "the {} element has no vertex_indices list",
                    el.name
                ));
            }
            have_faces |= (is_face || is_strip) && el.count > 0;
            let mut scalars = vec![0f64; el.props.len()];
            let mut list = Vec::new();
            for inst in 0..el.count {
                let trunc = || {
                    format!(
                        "element {} ends early at instance {inst} of {}",
                        el.name, el.count
                    )
                };
                for (pi, p) in el.props.iter().enumerate() {
                    match p {
                        Property::Scalar(t, _) => scalars[pi] = body.next(*t).ok_or_else(trunc)?,
                        Property::List(ct, it, _) => {
                            let n = body.next(*ct).ok_or_else(trunc)?;
                            if !(n >= 0.0 && n.fract() == 0.0) {
                                return Err(format!(
                                    "element {} instance {inst}: bad list length {n}",
                                    el.name
                                ));
                            }
                            let keep = Some(pi) == list_idx;
                            if keep {
                                list.clear();
                            }
                            for _ in 0..n as usize {
                                let v = body.next(*it).ok_or_else(trunc)?;
                                if keep {
                                    list.push(v);
                                }
                            }
                        }
                    }
                }
                if is_vertex {
                    let p = xyz.map(|i| scalars[i.expect("checked above")]);
                    if !p.iter().all(|c| c.is_finite()) {
                        return Err(format!("vertex {inst} is not finite: {p:?}"));
                    }
                    mesh.positions.push(p);
                } else if is_face || is_strip {
                    let idx = to_indices(&list, &el.name, inst)?;
                    if is_face {
                        for t in 1..idx.len().saturating_sub(1) {
                            mesh.push_triangle([idx[0], idx[t], idx[t + 1]]);
                        }
                    } else {
                        // Strips separated by -1 (None); odd triangles are flipped to keep winding.
                        for strip in idx.split(|i| i.is_none()) {
                            for t in 0..strip.len().saturating_sub(2) {
                                let (a, b, c) = (strip[t], strip[t + 1], strip[t + 2]);
                                let tri = if t % 2 == 0 { [a, b, c] } else { [b, a, c] };
                                mesh.push_triangle(tri);
                            }
                        }
                    }
                }
            }
        }
        if !have_faces || mesh.triangles.is_empty() {
            return Err("no faces (neither a face nor a tristrips element with triangles)".into());
        }
        let n = mesh.positions.len();
        if let Some(t) = mesh
            .triangles
            .iter()
            .find(|t| t.iter().any(|&i| i as usize >= n))
        {
            return Err(format!("triangle {t:?} indexes past the {n} vertices"));
        }
        Ok(mesh)
    }

    fn push_triangle(&mut self, t: [Option<u32>; 3]) {
        if let [Some(a), Some(b), Some(c)] = t
            && a != b
            && b != c
            && a != c
        {
            self.triangles.push([a, b, c]);
        }
    }

    /// Unit per-vertex normals: the sum of the adjacent faces' area-weighted
    /// normals (their unnormalized cross products), normalized. A vertex used
    /// by no face (or only by degenerate ones) gets `[0, 0, 0]`.
    pub fn vertex_normals(&self) -> Vec<[f64; 3]> {
        let mut acc = vec![[0f64; 3]; self.positions.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.positions[i as usize]);
            let u = sub(b, a);
            let v = sub(c, a);
            let n = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            for &i in t {
                for k in 0..3 {
                    acc[i as usize][k] += n[k];
                }
            }
        }
        for n in &mut acc {
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            *n = if l > 0.0 { n.map(|c| c / l) } else { [0.0; 3] };
        }
        acc
    }

    /// Indices of the vertices that at least one triangle uses, ascending.
    pub fn used_vertices(&self) -> Vec<u32> {
        let mut used = vec![false; self.positions.len()];
        for t in &self.triangles {
            for &i in t {
                used[i as usize] = true;
            }
        }
        (0..self.positions.len() as u32)
            .filter(|&i| used[i as usize])
            .collect()
    }

    /// The mesh in a local frame (`world − origin`, as f32), with per-vertex
    /// normals and flat u32 indices: the arguments of
    /// [`octasplat_player::Headless::render_mesh`].
    pub fn to_local(&self, origin: [f64; 3]) -> LocalMesh {
        let normals = self.vertex_normals();
        LocalMesh {
            positions: self
                .positions
                .iter()
                .map(|p| [0, 1, 2].map(|k| (p[k] - origin[k]) as f32))
                .collect(),
            normals: normals.iter().map(|n| n.map(|c| c as f32)).collect(),
            indices: self.triangles.iter().flatten().copied().collect(),
        }
    }
}

/// A mesh ready for the GPU, in a splat file's local frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LocalMesh {
    /// Local-frame positions.
    pub positions: Vec<[f32; 3]>,
    /// Unit per-vertex normals.
    pub normals: Vec<[f32; 3]>,
    /// Triangle indices, three per triangle.
    pub indices: Vec<u32>,
}

impl LocalMesh {
    /// Bounds of the vertices used by triangles (min, max).
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for &i in &self.indices {
            let p = self.positions[i as usize];
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn to_indices(list: &[f64], element: &str, inst: usize) -> Result<Vec<Option<u32>>, String> {
    list.iter()
        .map(|&v| {
            if v == -1.0 {
                Ok(None)
            } else if v >= 0.0 && v.fract() == 0.0 && v <= f64::from(u32::MAX) {
                Ok(Some(v as u32))
            } else {
                Err(format!(
                    "element {element} instance {inst}: bad vertex index {v}"
                ))
            }
        })
        .collect()
}

fn parse_header(bytes: &[u8]) -> Result<(Vec<Element>, Encoding, usize), String> {
    if !bytes.starts_with(b"ply") {
        return Err("not a PLY file (does not start with \"ply\")".into());
    }
    let mut at = 0;
    let mut enc = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut line_no = 0;
    loop {
        let end = bytes[at..]
            .iter()
            .position(|&b| b == b'\n')
            .ok_or("the header has no end_header line")?;
        let line = std::str::from_utf8(&bytes[at..at + end])
            .map_err(|_| format!("header line {} is not UTF-8", line_no + 1))?
            .trim();
        at += end + 1;
        line_no += 1;
        let words: Vec<&str> = line.split_whitespace().collect();
        let bad = || format!("header line {line_no}: cannot parse {line:?}");
        match words.first().copied() {
            Some("end_header") => break,
            Some("format") => {
                enc = Some(match words.get(1).copied() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::Little,
                    Some("binary_big_endian") => Encoding::Big,
                    _ => return Err(bad()),
                })
            }
            Some("element") => {
                let (Some(name), Some(count)) = (words.get(1), words.get(2)) else {
                    return Err(bad());
                };
                elements.push(Element {
                    name: name.to_string(),
                    count: count.parse().map_err(|_| bad())?,
                    props: Vec::new(),
                });
            }
            Some("property") => {
                let el = elements.last_mut().ok_or_else(|| {
                    format!("header line {line_no}: a property before any element")
                })?;
                let p = if words.get(1) == Some(&"list") {
                    match (words.get(2), words.get(3), words.get(4)) {
                        (Some(c), Some(i), Some(n)) => Property::List(
                            Scalar::parse(c).ok_or_else(bad)?,
                            Scalar::parse(i).ok_or_else(bad)?,
                            n.to_string(),
                        ),
                        _ => return Err(bad()),
                    }
                } else {
                    match (words.get(1), words.get(2)) {
                        (Some(t), Some(n)) => {
                            Property::Scalar(Scalar::parse(t).ok_or_else(bad)?, n.to_string())
                        }
                        _ => return Err(bad()),
                    }
                };
                el.props.push(p);
            }
            _ => {} // ply, comment, obj_info, vendor keywords
        }
    }
    let enc = enc.ok_or("the header has no format line")?;
    Ok((elements, enc, at))
}

#[cfg(test)]
mod tests {
    use super::*;

    const ASCII_QUAD: &str = "ply\nformat ascii 1.0\ncomment x\nelement vertex 4\nproperty float x\n\
        property float y\nproperty float z\nproperty float confidence\nelement face 1\n\
        property list uchar int vertex_indices\nend_header\n\
        0 0 0 1\n1 0 0 1\n1 1 0 1\n0 1 0 1\n4 0 1 2 3\n";

    #[test]
    fn ascii_quad_is_two_triangles_with_up_normals() {
        let m = Mesh::parse_ply(ASCII_QUAD.as_bytes()).unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        for n in m.vertex_normals() {
            assert!((n[2] - 1.0).abs() < 1e-12, "{n:?}");
        }
        assert_eq!(m.used_vertices(), vec![0, 1, 2, 3]);
    }

    #[test]
    fn binary_tristrips_keep_a_consistent_winding() {
        // A strip over a 2x3 grid of vertices in the z = 0 plane, then a restart and one more triangle.
        let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 6\nproperty float x\n\
            property float y\nproperty float z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n"
            .to_vec();
        for p in [[0., 0.], [0., 1.], [1., 0.], [1., 1.], [2., 0.], [2., 1.]] {
            for c in [p[0], p[1], 0f32] {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        let strip: [i32; 10] = [0, 1, 2, 3, 4, 5, -1, 2, 3, 4];
        b.extend_from_slice(&(strip.len() as i32).to_le_bytes());
        for i in strip {
            b.extend_from_slice(&i.to_le_bytes());
        }
        let m = Mesh::parse_ply(&b).unwrap();
        assert_eq!(m.triangles.len(), 5);
        // Every triangle of the strip faces the same way (all -z or all +z).
        let sign = |t: &[u32; 3]| {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let (u, v) = (sub(b, a), sub(c, a));
            (u[0] * v[1] - u[1] * v[0]).signum()
        };
        let s0 = sign(&m.triangles[0]);
        assert!(s0 != 0.0 && m.triangles.iter().all(|t| sign(t) == s0));
        for n in m.vertex_normals() {
            assert!((n[2].abs() - 1.0).abs() < 1e-12, "{n:?}");
        }
    }

    #[test]
    fn malformed_files_are_errors_naming_the_problem() {
        let truncated = &ASCII_QUAD[..ASCII_QUAD.len() - 4];
        let e = Mesh::parse_ply(truncated.as_bytes()).unwrap_err();
        assert!(e.contains("face") && e.contains("ends early"), "{e}");
        let no_faces = ASCII_QUAD
            .replace("element face 1", "element face 0")
            .replace("4 0 1 2 3\n", "");
        assert!(
            Mesh::parse_ply(no_faces.as_bytes())
                .unwrap_err()
                .contains("no faces")
        );
        let out_of_range = ASCII_QUAD.replace("4 0 1 2 3", "3 0 1 9");
        assert!(
            Mesh::parse_ply(out_of_range.as_bytes())
                .unwrap_err()
                .contains("past the 4")
        );
        assert!(Mesh::parse_ply(b"nope").unwrap_err().contains("not a PLY"));
        let no_end = "ply\nformat ascii 1.0\nelement vertex 1\n";
        assert!(
            Mesh::parse_ply(no_end.as_bytes())
                .unwrap_err()
                .contains("end_header")
        );
    }
}
