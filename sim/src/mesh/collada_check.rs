//! What the COLLADA importer reads from a document besides its meshes, and what it refuses
//! before mesh-loader reads it:
//! - the `<up_axis>`, so a Y-up file is turned Z up;
//! - the `<unit meter>`, which the importer applies itself to the placed vertices
//!   (mesh-loader scales the vertices but not the nodes' translations);
//! - the geometries the visual scene instances (only those are the tunnel); one instanced
//!   by two nodes (mesh-loader places each geometry once), or an instance of a geometry the
//!   document lacks, is refused with its line;
//! - a `<p>` whose vertex index lies beyond its positions, refused with its line
//!   (mesh-loader would index out of bounds);
//! - a `<float_array>` value that is not finite (`NaN`, `INF`), refused with its line and
//!   its place in the array (mesh-loader's vertex numbering is no place in the file).
//!
//! ```
//! use tunnel_sim::mesh::collada_check::{UpAxis, scan_collada};
//! let doc = r#"<COLLADA><asset><unit meter="0.01"/><up_axis>Y_UP</up_axis></asset></COLLADA>"#;
//! let s = scan_collada(doc).unwrap();
//! assert_eq!(s.up_axis, UpAxis::Y);
//! assert_eq!(s.unit_m, 0.01);
//! assert!(s.instanced.is_empty());
//! ```

use std::collections::BTreeSet;
use std::ops::Range;

use roxmltree::{Document, Node};

/// The document's up axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpAxis {
    /// `Y_UP` (COLLADA's default).
    Y,
    /// `Z_UP`, as Gazebo and this project's frames are.
    Z,
    /// `X_UP`.
    X,
}

/// What the scan found.
#[derive(Debug, Clone, PartialEq)]
pub struct ColladaScan {
    /// The `<asset><up_axis>`.
    pub up_axis: UpAxis,
    /// The `<asset><unit meter>`, m per file unit (1 without one).
    pub unit_m: f64,
    /// Where that attribute's value lies in the document, bytes.
    pub unit_value: Option<Range<usize>>,
    /// The ids of the geometries the visual scenes instance.
    pub instanced: BTreeSet<String>,
}

/// Scans a COLLADA document: what the importer applies, or why it refuses the document
/// (the XML parser's message with its line and column if it is not well-formed XML; else
/// the element and its line).
pub fn scan_collada(text: &str) -> Result<ColladaScan, String> {
    let doc = Document::parse(text).map_err(|e| e.to_string())?;
    let line = |n: Node| doc.text_pos_at(n.range().start).row;
    let up = doc
        .descendants()
        .find(|n| n.has_tag_name("up_axis"))
        .and_then(|n| n.text())
        .map(str::trim);
    let up_axis = match up {
        Some("Z_UP") => UpAxis::Z,
        Some("X_UP") => UpAxis::X,
        _ => UpAxis::Y,
    };
    let unit = doc
        .descendants()
        .find(|n| n.has_tag_name("unit") && n.parent().is_some_and(|p| p.has_tag_name("asset")));
    let unit_attr = unit.and_then(|n| n.attributes().find(|a| a.name() == "meter"));
    let unit_m = match unit_attr {
        None => 1.0,
        Some(a) => a
            .value()
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|u| u.is_finite() && *u > 0.0)
            .ok_or_else(|| {
                format!(
                    "<unit meter=\"{}\"> at line {} is not a positive length",
                    a.value(),
                    unit.map_or(0, line)
                )
            })?,
    };
    let instanced = instanced_geometries(&doc)?;
    check_vertex_indices(&doc)?;
    check_float_arrays(&doc)?;
    Ok(ColladaScan {
        up_axis,
        unit_m,
        unit_value: unit_attr.map(|a| a.range_value()),
        instanced,
    })
}

/// The ids of the geometries instanced under `<library_visual_scenes>`; an error names a
/// geometry instanced twice, or an instance of a geometry the document lacks, with the line
/// of that instance.
fn instanced_geometries(doc: &Document) -> Result<BTreeSet<String>, String> {
    let geometries: BTreeSet<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("geometry"))
        .filter_map(|n| n.attribute("id"))
        .collect();
    let mut instanced = BTreeSet::new();
    let scenes = doc
        .descendants()
        .filter(|n| n.has_tag_name("library_visual_scenes"));
    for n in scenes
        .flat_map(|l| l.descendants())
        .filter(|n| n.has_tag_name("instance_geometry"))
    {
        let row = doc.text_pos_at(n.range().start).row;
        let url = n.attribute("url").unwrap_or_default();
        let id = url.strip_prefix('#').unwrap_or(url);
        if !geometries.contains(id) {
            return Err(format!(
                "<instance_geometry url=\"{url}\"> at line {row} names no geometry of the file"
            ));
        }
        if !instanced.insert(id.to_string()) {
            return Err(format!(
                "geometry {url} is instanced again at line {row}: each geometry must be placed \
                 by one node"
            ));
        }
    }
    Ok(instanced)
}

/// Refuses a primitive's `<p>` with a vertex index beyond its positions, naming its line.
fn check_vertex_indices(doc: &Document) -> Result<(), String> {
    const PRIMITIVES: [&str; 6] = [
        "triangles",
        "polylist",
        "polygons",
        "trifans",
        "tristrips",
        "lines",
    ];
    let by_id = |id: &str| {
        let id = id.strip_prefix('#').unwrap_or(id);
        doc.descendants().find(|n| n.attribute("id") == Some(id))
    };
    for prim in doc
        .descendants()
        .filter(|n| PRIMITIVES.iter().any(|t| n.has_tag_name(*t)))
    {
        let inputs: Vec<Node> = prim
            .children()
            .filter(|c| c.has_tag_name("input"))
            .collect();
        let offset = |c: &Node| c.attribute("offset").and_then(|o| o.parse::<usize>().ok());
        let stride = inputs.iter().filter_map(offset).max().map_or(1, |m| m + 1);
        let Some(vertex) = inputs
            .iter()
            .find(|c| c.attribute("semantic") == Some("VERTEX"))
        else {
            continue;
        };
        let Some(count) = vertex
            .attribute("source")
            .and_then(by_id)
            .and_then(|v| {
                v.children()
                    .find(|c| c.attribute("semantic") == Some("POSITION"))
            })
            .and_then(|c| c.attribute("source"))
            .and_then(by_id)
            .and_then(position_count)
        else {
            continue;
        };
        let k = offset(vertex).unwrap_or(0);
        for p in prim.children().filter(|c| c.has_tag_name("p")) {
            let bad = p
                .text()
                .unwrap_or_default()
                .split_ascii_whitespace()
                .skip(k)
                .step_by(stride)
                .filter_map(|t| t.parse::<u64>().ok())
                .find(|&i| i >= count);
            if let Some(i) = bad {
                return Err(format!(
                    "<p> at line {} refers to vertex {i}, but its positions hold {count}",
                    doc.text_pos_at(p.range().start).row
                ));
            }
        }
    }
    Ok(())
}

/// Refuses a `<float_array>` value that parses as a number but is not finite, naming its
/// line and its place in the array (1-based); a word that is no number is left to
/// mesh-loader, which refuses it.
fn check_float_arrays(doc: &Document) -> Result<(), String> {
    for text in doc
        .descendants()
        .filter(|n| n.has_tag_name("float_array"))
        .filter_map(|n| n.first_child())
        .filter(|t| t.is_text())
    {
        let words = text.text().unwrap_or_default();
        let bad = words
            .split_ascii_whitespace()
            .enumerate()
            .find(|(_, w)| w.parse::<f32>().is_ok_and(|v| !v.is_finite()));
        if let Some((k, word)) = bad {
            let offset = word.as_ptr() as usize - words.as_ptr() as usize;
            let row = doc.text_pos_at(text.range().start + offset).row;
            return Err(format!(
                "<float_array> value {} ({word}) at line {row} is not finite",
                k + 1
            ));
        }
    }
    Ok(())
}

/// The number of points of a `<source>`: its accessor's count, else its array's count / 3.
fn position_count(source: Node) -> Option<u64> {
    let accessor = source.descendants().find(|n| n.has_tag_name("accessor"));
    if let Some(c) = accessor.and_then(|a| a.attribute("count")) {
        return c.parse().ok();
    }
    source
        .descendants()
        .find(|n| n.has_tag_name("float_array"))
        .and_then(|a| a.attribute("count"))
        .and_then(|c| c.parse::<u64>().ok())
        .map(|c| c / 3)
}

/// A point of a file with up axis `up` in this project's Z-up frame (x forward, z up): Y up
/// turns about x by +90° ((x, y, z) → (x, −z, y)); X up turns about y by −90°.
pub fn to_z_up(up: UpAxis, [x, y, z]: [f64; 3]) -> [f64; 3] {
    match up {
        UpAxis::Z => [x, y, z],
        UpAxis::Y => [x, -z, y],
        UpAxis::X => [-z, y, x],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn up_is_z_after_the_turn_and_a_missing_up_axis_is_y() {
        assert_eq!(to_z_up(UpAxis::Y, [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
        assert_eq!(to_z_up(UpAxis::X, [1.0, 0.0, 0.0]), [0.0, 0.0, 1.0]);
        let s = scan_collada("<COLLADA/>").unwrap();
        assert_eq!(s.up_axis, UpAxis::Y);
    }

    #[test]
    fn a_geometry_instanced_twice_or_missing_is_refused_with_its_line() {
        let doc = |third: &str| {
            format!(
                "<COLLADA><library_geometries><geometry id=\"g\"/><geometry id=\"h\"/>\
                 </library_geometries>\n<library_visual_scenes>\n\
                 <node><instance_geometry url=\"#g\"/></node>\n\
                 <node><instance_geometry url=\"#h\"/></node>\n\
                 <node><instance_geometry url=\"#{third}\"/></node>\n\
                 </library_visual_scenes></COLLADA>"
            )
        };
        let e = scan_collada(&doc("g")).unwrap_err();
        assert!(e.contains("#g") && e.contains("line 5"), "{e}");
        let e = scan_collada(&doc("nothere")).unwrap_err();
        assert!(e.contains("#nothere") && e.contains("line 5"), "{e}");
        let one = "<COLLADA><library_geometries><geometry id=\"g\"/><geometry id=\"h\"/>\
                   </library_geometries><library_visual_scenes>\
                   <node><instance_geometry url=\"#h\"/></node></library_visual_scenes></COLLADA>";
        assert_eq!(
            scan_collada(one).unwrap().instanced,
            ["h".to_string()].into()
        );
    }

    #[test]
    fn a_vertex_index_beyond_the_positions_is_refused_with_the_line_of_its_p() {
        let doc = |p: &str| {
            format!(
                "<COLLADA><library_geometries><geometry id=\"g\"><mesh>\n\
                 <source id=\"pos\"><float_array count=\"9\">0 0 0 1 0 0 0 1 0</float_array>\
                 <technique_common><accessor count=\"3\" stride=\"3\"/></technique_common></source>\n\
                 <vertices id=\"v\"><input semantic=\"POSITION\" source=\"#pos\"/></vertices>\n\
                 <triangles count=\"1\"><input semantic=\"VERTEX\" source=\"#v\" offset=\"0\"/>\
                 <input semantic=\"NORMAL\" source=\"#n\" offset=\"1\"/>\n<p>{p}</p></triangles>\
                 </mesh></geometry></library_geometries></COLLADA>"
            )
        };
        // Pairs (vertex, normal): the normals' indices are not the positions'.
        assert!(scan_collada(&doc("0 7 1 7 2 7")).is_ok());
        let e = scan_collada(&doc("0 0 1 0 5000 0")).unwrap_err();
        assert!(
            e.contains("line 5") && e.contains("5000") && e.contains('3'),
            "{e}"
        );
    }

    #[test]
    fn a_value_that_is_not_finite_is_refused_with_its_line_and_place() {
        let doc = |values: &str| {
            format!(
                "<COLLADA>\n<source id=\"pos\"><float_array count=\"6\">{values}</float_array></source></COLLADA>"
            )
        };
        assert!(scan_collada(&doc("0 0 0\n1 0 0")).is_ok());
        let e = scan_collada(&doc("0 0 0\n1 NaN 0")).unwrap_err();
        assert!(e.contains("value 5 (NaN) at line 3"), "{e}");
        let e = scan_collada(&doc("-inf 0 0 1 0 0")).unwrap_err();
        assert!(e.contains("value 1 (-inf) at line 2"), "{e}");
    }

    #[test]
    fn a_unit_that_is_no_length_is_refused() {
        let doc = |u: &str| format!("<COLLADA><asset>\n<unit meter=\"{u}\"/></asset></COLLADA>");
        assert_eq!(scan_collada(&doc("0.0254")).unwrap().unit_m, 0.0254);
        for bad in ["0", "-1", "cm", "NaN"] {
            let e = scan_collada(&doc(bad)).unwrap_err();
            assert!(e.contains("line 2"), "{bad}: {e}");
        }
    }

    #[test]
    fn malformed_xml_says_where() {
        let e = scan_collada("<COLLADA>\n<asset>\n</COLLADA>").unwrap_err();
        assert!(e.contains("3:"), "{e}");
    }
}
