//! A check of an OBJ file's own text before it is parsed, so that an error names the
//! file's vertex, face and line (the parser renumbers vertices per object).
//!
//! Each `v` line must hold finite coordinates that an `f32` can hold (the ray caster's
//! precision); each `f` line's vertex references (`i`, `i/t`, `i//n`, `i/t/n`; 1-based,
//! negative ones counting back from the last vertex) must name a vertex defined before
//! it, and a face needs three of them. A `v` coordinate or an `f` vertex reference that
//! is no number is refused with its line too; other lines are left to the parser.
//!
//! ```
//! use tunnel_sim::mesh::obj_check::{check_obj_text, ObjDefect};
//! assert_eq!(check_obj_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), None);
//! assert_eq!(
//!     check_obj_text("v 0 0 0\nv 1 nan 0\n"),
//!     Some(ObjDefect::NonFiniteVertex { line: 2, vertex: 2 })
//! );
//! assert_eq!(
//!     check_obj_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 3\nf 1 -1 7\n"),
//!     Some(ObjDefect::MissingVertex { line: 6, face: 2, reference: 7 })
//! );
//! ```

/// The first defect of an OBJ text, in the file's own numbering (all 1-based).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ObjDefect {
    /// Vertex `vertex` (its `v` line `line`) has a coordinate that is not a finite `f32`.
    NonFiniteVertex {
        /// Line of the file.
        line: usize,
        /// The vertex's number in the file.
        vertex: usize,
    },
    /// Face `face` (its `f` line `line`) refers to vertex `reference`, which is not defined
    /// before it.
    MissingVertex {
        /// Line of the file.
        line: usize,
        /// The face's number in the file.
        face: usize,
        /// The reference as written.
        reference: i64,
    },
    /// Line `line` holds `word` where a number belongs (a `v` coordinate, an `f` vertex
    /// reference).
    NotANumber {
        /// Line of the file.
        line: usize,
        /// The word as written (its first 32 characters).
        word: String,
    },
    /// Vertex `vertex` (its `v` line `line`) has fewer than three coordinates.
    ShortVertex {
        /// Line of the file.
        line: usize,
        /// The vertex's number in the file.
        vertex: usize,
    },
    /// Line `line` is not UTF-8 text (a binary file, a wrong encoding).
    NotText {
        /// Line of the file.
        line: usize,
    },
    /// Face `face` (its `f` line `line`) has fewer than three vertices.
    ShortFace {
        /// Line of the file.
        line: usize,
        /// The face's number in the file.
        face: usize,
    },
}

/// The first defect of an OBJ file's `bytes`: the first line that is not UTF-8
/// text, else [`check_obj_text`]'s.
pub fn check_obj_bytes(bytes: &[u8]) -> Option<ObjDefect> {
    match std::str::from_utf8(bytes) {
        Ok(text) => check_obj_text(text),
        Err(e) => {
            let before = &bytes[..e.valid_up_to()];
            let line = 1 + before.iter().filter(|b| **b == b'\n').count();
            Some(ObjDefect::NotText { line })
        }
    }
}

/// The first defect of `text`, or `None`.
pub fn check_obj_text(text: &str) -> Option<ObjDefect> {
    let (mut vertices, mut faces) = (0usize, 0usize);
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                vertices += 1;
                let coords: Vec<&str> = words.take(3).collect();
                if let Some(w) = coords.iter().find(|w| w.parse::<f64>().is_err()) {
                    return Some(not_a_number(line_no, w));
                }
                if coords.len() < 3 {
                    return Some(ObjDefect::ShortVertex {
                        line: line_no,
                        vertex: vertices,
                    });
                }
                if !finite_f32(coords.into_iter()) {
                    return Some(ObjDefect::NonFiniteVertex {
                        line: line_no,
                        vertex: vertices,
                    });
                }
            }
            Some("f") => {
                faces += 1;
                if let Some(d) = face_defect(words, line_no, faces, vertices) {
                    return Some(d);
                }
            }
            _ => {}
        }
    }
    None
}

/// The defect of face `face` on line `line`, whose vertex references are `words`, with
/// `defined` vertices before it.
fn face_defect<'a>(
    words: impl Iterator<Item = &'a str>,
    line: usize,
    face: usize,
    defined: usize,
) -> Option<ObjDefect> {
    let mut count = 0usize;
    for w in words {
        count += 1;
        let Ok(r) = w.split('/').next().unwrap_or_default().parse::<i64>() else {
            return Some(not_a_number(line, w));
        };
        if let Some(reference) = missing(r, defined) {
            return Some(ObjDefect::MissingVertex {
                line,
                face,
                reference,
            });
        }
    }
    (count < 3).then_some(ObjDefect::ShortFace { line, face })
}

fn not_a_number(line: usize, word: &str) -> ObjDefect {
    ObjDefect::NotANumber {
        line,
        word: word.chars().take(32).collect(),
    }
}

/// False when a coordinate is not finite as an `f32` (the caller has refused a word that
/// is no number before).
fn finite_f32<'a>(words: impl Iterator<Item = &'a str>) -> bool {
    words
        .filter_map(|w| w.parse::<f64>().ok())
        .all(|x| x.is_finite() && (x as f32).is_finite())
}

/// The vertex reference `r` of a face word when it names no vertex among the `defined`
/// ones.
fn missing(r: i64, defined: usize) -> Option<i64> {
    let defined = i64::try_from(defined).unwrap_or(i64::MAX);
    let resolved = if r < 0 { defined + 1 + r } else { r };
    (!(1..=defined).contains(&resolved)).then_some(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_vertex_and_bytes_that_are_no_text_name_their_line() {
        assert_eq!(
            check_obj_text("v 0 0 0\nv 1.0 2.0\n"),
            Some(ObjDefect::ShortVertex { line: 2, vertex: 2 })
        );
        assert_eq!(
            check_obj_bytes(b"v 0 0 0\n# ok\n\xff\xfe\x00v\n"),
            Some(ObjDefect::NotText { line: 3 })
        );
        assert_eq!(
            check_obj_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
            None
        );
    }

    #[test]
    fn the_files_own_vertex_number_is_named_across_objects() {
        // Two objects: the parser numbers the second object's vertices from 1 again.
        let text = "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no b\nv 0 0 1\nv inf 0 1\n";
        assert_eq!(
            check_obj_text(text),
            Some(ObjDefect::NonFiniteVertex { line: 8, vertex: 5 })
        );
    }

    #[test]
    fn a_word_that_is_no_number_and_a_face_of_two_vertices_are_named_by_line() {
        let v = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        let word = |w: &str| w.to_string();
        assert_eq!(
            check_obj_text(&format!("{v}f 1 two 3\n")),
            Some(ObjDefect::NotANumber {
                line: 4,
                word: word("two")
            })
        );
        assert_eq!(
            check_obj_text("v 0 zero 0\n"),
            Some(ObjDefect::NotANumber {
                line: 1,
                word: word("zero")
            })
        );
        assert_eq!(
            check_obj_text(&format!("{v}f 1 2 3\nf 1 2\n")),
            Some(ObjDefect::ShortFace { line: 5, face: 2 })
        );
    }

    #[test]
    fn coordinates_beyond_f32_are_not_finite() {
        assert_eq!(
            check_obj_text("v 0 0 1e39\n"),
            Some(ObjDefect::NonFiniteVertex { line: 1, vertex: 1 })
        );
    }

    #[test]
    fn references_with_texture_and_normal_and_relative_ones_are_resolved() {
        let ok = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1 2//2 -1\n";
        assert_eq!(check_obj_text(ok), None);
        for (face, reference) in [("f 1 2 0", 0), ("f 1 2 -4", -4), ("f 1/5 2 3", 1)] {
            let text = format!("v 0 0 0\nv 1 0 0\nv 0 1 0\n{face}\n");
            let got = check_obj_text(&text);
            if reference == 1 {
                assert_eq!(got, None, "a texture index is not a vertex");
            } else {
                assert_eq!(
                    got,
                    Some(ObjDefect::MissingVertex {
                        line: 4,
                        face: 1,
                        reference
                    })
                );
            }
        }
    }

    #[test]
    fn a_face_before_its_vertex_is_missing_it() {
        assert_eq!(
            check_obj_text("v 0 0 0\nf 1 2 3\nv 1 0 0\nv 0 1 0\n"),
            Some(ObjDefect::MissingVertex {
                line: 2,
                face: 1,
                reference: 2
            })
        );
    }
}
