//! What the COLLADA importer reads from a document besides its meshes: the `<up_axis>`, so
//! a Y-up file is turned Z up, and the geometries that more than one node instances, which
//! it refuses (mesh-loader places each geometry once).
//!
//! ```
//! use tunnel_sim::mesh::collada_check::{UpAxis, scan_collada};
//! let doc = r#"<COLLADA><asset><up_axis>Y_UP</up_axis></asset></COLLADA>"#;
//! let s = scan_collada(doc).unwrap();
//! assert_eq!(s.up_axis, UpAxis::Y);
//! assert!(s.instanced_twice.is_none());
//! ```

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
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ColladaScan {
    /// The `<asset><up_axis>`.
    pub up_axis: UpAxis,
    /// A geometry instanced by two or more nodes: its URL and the line of its second
    /// instance.
    pub instanced_twice: Option<(String, u32)>,
}

/// Scans a COLLADA document; the XML parser's message (with its line and column) if it
/// is not well-formed XML.
pub fn scan_collada(text: &str) -> Result<ColladaScan, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| e.to_string())?;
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
    let mut seen = std::collections::BTreeSet::new();
    let instanced_twice = doc
        .descendants()
        .filter(|n| n.has_tag_name("instance_geometry"))
        .filter_map(|n| Some((n.attribute("url")?, n)))
        .find(|(url, _)| !seen.insert(*url))
        .map(|(url, n)| (url.to_string(), doc.text_pos_at(n.range().start).row));
    Ok(ColladaScan {
        up_axis,
        instanced_twice,
    })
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
    fn a_geometry_instanced_twice_is_found_with_its_line() {
        let doc = "<COLLADA>\n<node><instance_geometry url=\"#g\"/></node>\n\
                   <node><instance_geometry url=\"#h\"/></node>\n\
                   <node><instance_geometry url=\"#g\"/></node>\n</COLLADA>";
        let s = scan_collada(doc).unwrap();
        assert_eq!(s.instanced_twice, Some(("#g".into(), 4)));
    }

    #[test]
    fn malformed_xml_says_where() {
        let e = scan_collada("<COLLADA>\n<asset>\n</COLLADA>").unwrap_err();
        assert!(e.contains("3:"), "{e}");
    }
}
