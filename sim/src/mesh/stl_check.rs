//! A check of an STL file's own bytes before it is parsed, so that a vertex that is not
//! finite is named as the file holds it: by its line in an ASCII STL, by its facet (its
//! 50-byte record, 1-based) in a binary one. The parser merges vertices by position, so
//! its numbering is no place a user can find in the file.
//!
//! ```
//! use tunnel_sim::mesh::stl_check::{first_non_finite_vertex, StlDefect};
//! let ascii = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 nan 0\n";
//! assert_eq!(first_non_finite_vertex(ascii.as_bytes()), Some(StlDefect::Line(5)));
//! let mut binary = vec![0u8; 84 + 2 * 50];
//! binary[80] = 2;
//! binary[84 + 50 + 12 + 4..84 + 50 + 12 + 8].copy_from_slice(&f32::INFINITY.to_le_bytes());
//! assert_eq!(first_non_finite_vertex(&binary), Some(StlDefect::Facet(2)));
//! ```

/// Where an STL file's first vertex that is not finite lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StlDefect {
    /// The line of an ASCII STL's `vertex` (1-based).
    Line(usize),
    /// The facet of a binary STL (1-based).
    Facet(usize),
}

impl std::fmt::Display for StlDefect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StlDefect::Line(n) => write!(f, "line {n}"),
            StlDefect::Facet(n) => write!(f, "facet {n}"),
        }
    }
}

/// Bytes of a binary STL before its first facet: an 80-byte header and the count.
pub(super) const HEADER_BYTES: usize = 84;
/// Bytes of one binary facet: normal, three vertices (f32 × 3 each) and a u16.
pub(super) const FACET_BYTES: usize = 50;
/// Offset of the first vertex in a facet record (after the normal).
const VERTICES_AT: usize = 12;

/// The first vertex of `bytes` (a whole STL file) with a coordinate that is not a finite
/// `f32`, or `None`. A file starting `solid` is read as ASCII unless it has the binary
/// size its count gives. A coordinate that is no number is left to the parser.
pub fn first_non_finite_vertex(bytes: &[u8]) -> Option<StlDefect> {
    if bytes.starts_with(b"solid") && !has_binary_size(bytes) {
        first_in_ascii(&String::from_utf8_lossy(bytes))
    } else {
        first_in_binary(bytes)
    }
}

/// The facet count a binary STL's header gives (`None` for a file shorter than it).
pub(super) fn header_facets(bytes: &[u8]) -> Option<u32> {
    let c = bytes.get(80..HEADER_BYTES)?;
    Some(u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}

/// The size of a binary STL of `facets` facets, bytes.
pub(super) fn binary_size(facets: u32) -> u64 {
    HEADER_BYTES as u64 + FACET_BYTES as u64 * u64::from(facets)
}

fn has_binary_size(bytes: &[u8]) -> bool {
    header_facets(bytes).is_some_and(|n| binary_size(n) == bytes.len() as u64)
}

fn first_in_ascii(text: &str) -> Option<StlDefect> {
    text.lines().enumerate().find_map(|(i, line)| {
        let mut words = line.split_ascii_whitespace();
        let non_finite = words.next() == Some("vertex")
            && words.any(|w| w.parse::<f32>().is_ok_and(|c| !c.is_finite()));
        non_finite.then_some(StlDefect::Line(i + 1))
    })
}

fn first_in_binary(bytes: &[u8]) -> Option<StlDefect> {
    let facets = bytes.get(HEADER_BYTES..)?.chunks_exact(FACET_BYTES);
    facets.enumerate().find_map(|(i, facet)| {
        let vertices = &facet[VERTICES_AT..VERTICES_AT + 36];
        let non_finite = vertices
            .chunks_exact(4)
            .any(|c| !f32::from_le_bytes([c[0], c[1], c[2], c[3]]).is_finite());
        non_finite.then_some(StlDefect::Facet(i + 1))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary(facets: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut b = vec![0u8; HEADER_BYTES];
        b[80..84].copy_from_slice(&(facets.len() as u32).to_le_bytes());
        for f in facets {
            b.extend_from_slice(&[0u8; 12]);
            for c in f.iter().flatten() {
                b.extend_from_slice(&c.to_le_bytes());
            }
            b.extend_from_slice(&[0u8; 2]);
        }
        b
    }

    #[test]
    fn a_finite_file_has_no_defect_and_the_first_bad_facet_is_named() {
        let good = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let bad = [[0.0, 0.0, 0.0], [1.0, f32::NAN, 0.0], [0.0, 1.0, 0.0]];
        assert_eq!(first_non_finite_vertex(&binary(&[good, good])), None);
        assert_eq!(
            first_non_finite_vertex(&binary(&[good, good, bad, bad])),
            Some(StlDefect::Facet(3))
        );
        // A normal that is not finite is no vertex.
        let mut b = binary(&[good]);
        b[HEADER_BYTES..HEADER_BYTES + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        assert_eq!(first_non_finite_vertex(&b), None);
    }

    #[test]
    fn a_binary_file_whose_header_says_solid_is_still_binary() {
        let bad = [[f32::INFINITY, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let mut b = binary(&[bad]);
        b[..5].copy_from_slice(b"solid");
        assert_eq!(first_non_finite_vertex(&b), Some(StlDefect::Facet(1)));
    }

    #[test]
    fn an_ascii_vertex_names_its_line_and_a_word_is_left_to_the_parser() {
        let text = "solid t\n facet normal nan 0 1\n  outer loop\n   vertex 0 0 0\n   \
                    vertex 1 x 0\n   vertex 0 -inf 0\n  endloop\n endfacet\nendsolid t\n";
        assert_eq!(
            first_non_finite_vertex(text.as_bytes()),
            Some(StlDefect::Line(6))
        );
    }
}
