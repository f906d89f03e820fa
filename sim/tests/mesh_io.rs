//! Mesh and axis files: OBJ round trip (same mesh, same ray-cast ranges), STL and COLLADA
//! import, and clear errors for bad files.

use std::path::PathBuf;

use rand::SeedableRng;
use tunnel_sim::lidar::{LidarModel, LidarPair, empty_scan_sample};
use tunnel_sim::mesh::{
    MeshImportError, export_axis_csv, export_obj, read_axis_csv, read_axis_csv_detect, read_mesh,
    read_obj, read_stl,
};
use tunnel_sim::tunnel::{Shape, Tunnel, TunnelSpec, generate};
use tunnel_sim::world::World;

struct TempDir(PathBuf);
impl TempDir {
    fn new(tag: &str) -> TempDir {
        let p = std::env::temp_dir().join(format!("tunnel-sim-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    fn file(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn rough_tunnel() -> Tunnel {
    let mut spec = TunnelSpec::new(Shape::S);
    spec.length_m = 50.0;
    spec.roughness = 0.25;
    spec.seed = 21;
    spec.ring_step_m = 0.4;
    spec.segments = 32;
    generate(&spec).unwrap()
}

/// Noise-free ranges of both LiDARs at poses along the axis.
fn ranges(world: &World, tunnel: &Tunnel) -> Vec<f32> {
    let mut top = LidarModel::default_top();
    top.range_noise_sigma_m = 0.0;
    let mut bottom = LidarModel::default_bottom();
    bottom.range_noise_sigma_m = 0.0;
    let lidars = LidarPair::new(top, bottom).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut scan = empty_scan_sample();
    let mut out = Vec::new();
    for s in [5.0, 17.0, 25.0, 33.3, 45.0] {
        lidars.cast(world, &tunnel.axis.pose_at(s), 0, 0, &mut rng, &mut scan);
        out.extend_from_slice(scan.top.ranges());
        out.extend_from_slice(scan.bottom.ranges());
    }
    out
}

/// The largest difference between two lists of ranges; a ray that returns in one list and
/// not in the other (NaN) differs infinitely, so a mesh placed away from the poses cannot
/// pass for the same one.
fn worst_difference(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    assert!(
        a.iter().any(|r| r.is_finite()),
        "the reference has no return"
    );
    a.iter()
        .zip(b)
        .map(|(x, y)| match (x.is_nan(), y.is_nan()) {
            (true, true) => 0.0,
            (false, false) => (x - y).abs(),
            _ => f32::INFINITY,
        })
        .fold(0.0, f32::max)
}

#[test]
fn obj_round_trip_is_exact_and_casts_the_same_ranges() {
    let dir = TempDir::new("obj");
    let tunnel = rough_tunnel();
    let obj = dir.file("t.obj");
    let csv = dir.file("t.csv");
    export_obj(&tunnel.mesh, &obj).unwrap();
    export_axis_csv(&tunnel.axis, &csv).unwrap();
    let mesh = read_obj(&obj).unwrap();
    assert_eq!(mesh.vertices.len(), tunnel.mesh.vertices.len());
    assert_eq!(mesh.triangles.len(), tunnel.mesh.triangles.len());
    // tobj renumbers vertices in order of first use; triangles keep their order, and every
    // triangle's corners come back bit-exact.
    let corners = |m: &tunnel_sim::mesh::Mesh| -> Vec<u64> {
        m.triangles
            .iter()
            .flat_map(|t| {
                t.iter()
                    .flat_map(|&i| m.vertices[i as usize].map(f64::to_bits))
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    assert!(
        corners(&mesh) == corners(&tunnel.mesh),
        "triangle corners differ"
    );
    let axis = read_axis_csv(&csv, false).unwrap();
    assert_eq!(axis.samples().len(), tunnel.axis.samples().len());
    assert!((axis.length_m() - tunnel.axis.length_m()).abs() < 1e-6);
    let a = ranges(&World::from_tunnel(&tunnel).unwrap(), &tunnel);
    let imported = World::new(&mesh, Some(axis)).unwrap();
    let b = ranges(&imported, &tunnel);
    assert_eq!(a.len(), 5 * 720);
    assert!(a.iter().all(|r| r.is_finite()));
    assert_eq!(
        a.iter().map(|r| r.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|r| r.to_bits()).collect::<Vec<_>>()
    );
}

#[test]
fn stl_import_casts_the_same_ranges() {
    let dir = TempDir::new("stl");
    let tunnel = rough_tunnel();
    let path = dir.file("t.stl");
    let triangles: Vec<stl_io::Triangle> = tunnel
        .mesh
        .triangles
        .iter()
        .map(|t| {
            let v = t.map(|i| {
                let p = tunnel.mesh.vertices[i as usize];
                stl_io::Vertex::new([p[0] as f32, p[1] as f32, p[2] as f32])
            });
            stl_io::Triangle {
                normal: stl_io::Normal::new([0.0, 0.0, 0.0]),
                vertices: v,
            }
        })
        .collect();
    let mut file = std::fs::File::create(&path).unwrap();
    stl_io::write_stl(&mut file, triangles.iter()).unwrap();
    drop(file);
    let mesh = read_mesh(&path).unwrap();
    assert_eq!(mesh.triangles.len(), tunnel.mesh.triangles.len());
    // A binary file cut short, or whose header counts fewer triangles than it
    // holds, is refused instead of read in part.
    let bytes = std::fs::read(&path).unwrap();
    let n = tunnel.mesh.triangles.len();
    let bad = dir.file("bad.stl");
    let mut fewer = bytes.clone();
    fewer[80..84].copy_from_slice(&((n / 2) as u32).to_le_bytes());
    for (what, b) in [
        ("truncated", &bytes[..bytes.len() - 23]),
        ("undercounted", &fewer[..]),
    ] {
        std::fs::write(&bad, b).unwrap();
        let e = read_mesh(&bad).unwrap_err().to_string();
        assert!(
            e.contains("bad.stl") && e.contains("header says"),
            "{what}: {e}"
        );
    }
    // A vertex that is not finite is named by its facet, as the file holds it (the parser
    // merges vertices, so its numbering is no place in the file).
    let mut nan = bytes.clone();
    let third_facet_y = 84 + 2 * 50 + 12 + 4;
    nan[third_facet_y..third_facet_y + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&bad, &nan).unwrap();
    let e = read_mesh(&bad).unwrap_err().to_string();
    assert!(
        e.contains("bad.stl, facet 3: a vertex is not finite"),
        "{e}"
    );
    // STL stores f32: ranges agree to f32 rounding. Without an axis file the world has no axis.
    let world = World::new(&mesh, None).unwrap();
    assert!(world.axis().is_none());
    assert!(
        world
            .require_axis()
            .unwrap_err()
            .to_string()
            .contains("unavailable")
    );
    let a = ranges(&World::from_tunnel(&tunnel).unwrap(), &tunnel);
    let b = ranges(&world, &tunnel);
    let worst = worst_difference(&a, &b);
    assert!(worst < 1e-4, "worst range difference {worst}");
}

/// `tunnel` as a COLLADA document whose one node places it: its vertices are written
/// moved by −`shift_m` along x and in file units of `unit` metres, and the node moves them
/// back, so both the node's transform and the file's unit must be applied to get the
/// tunnel back.
fn collada(tunnel: &Tunnel, shift_m: f64, unit: f64, y_up: bool) -> String {
    let m = &tunnel.mesh;
    let positions: Vec<String> = m
        .vertices
        .iter()
        .map(|v| {
            let [x, y, z] = [(v[0] - shift_m) / unit, v[1] / unit, v[2] / unit];
            // Y up: the file's y is the project's z, its z the project's −y.
            let [fy, fz] = if y_up { [z, -y] } else { [y, z] };
            format!("{x} {fy} {fz}")
        })
        .collect();
    let up = if y_up { "Y_UP" } else { "Z_UP" };
    let indices: Vec<String> = m
        .triangles
        .iter()
        .map(|t| format!("{} {} {}", t[0], t[1], t[2]))
        .collect();
    let (n, k) = (m.vertices.len(), m.triangles.len());
    let tx = shift_m / unit;
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="u" meter="{unit}"/><up_axis>{up}</up_axis></asset>
  <library_geometries>
    <geometry id="tunnel-mesh" name="tunnel">
      <mesh>
        <source id="tunnel-positions">
          <float_array id="tunnel-positions-array" count="{c}">{positions}</float_array>
          <technique_common>
            <accessor source="#tunnel-positions-array" count="{n}" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="tunnel-vertices"><input semantic="POSITION" source="#tunnel-positions"/></vertices>
        <triangles count="{k}"><input semantic="VERTEX" source="#tunnel-vertices" offset="0"/><p>{indices}</p></triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="Scene" name="Scene">
      <node id="tunnel-node" name="tunnel" type="NODE">
        <matrix sid="transform">1 0 0 {tx} 0 1 0 0 0 0 1 0 0 0 0 1</matrix>
        <instance_geometry url="#tunnel-mesh" name="tunnel"/>
      </node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>
"##,
        c = 3 * n,
        positions = positions.join(" "),
        indices = indices.join(" "),
    )
}

#[test]
fn collada_import_applies_the_node_transform_and_the_unit_and_casts_the_same_ranges() {
    let dir = TempDir::new("dae");
    let tunnel = rough_tunnel();
    let reference = ranges(&World::from_tunnel(&tunnel).unwrap(), &tunnel);
    for (shift_m, unit, y_up) in [
        (0.0, 1.0, false),
        (40.0, 1.0, false),
        (40.0, 0.01, false),
        (40.0, 1.0, true),
    ] {
        let path = dir.file("t.DAE");
        std::fs::write(&path, collada(&tunnel, shift_m, unit, y_up)).unwrap();
        let mesh = read_mesh(&path).unwrap();
        assert_eq!(mesh.triangles.len(), tunnel.mesh.triangles.len());
        let world = World::new(&mesh, None).unwrap();
        let worst = worst_difference(&reference, &ranges(&world, &tunnel));
        // COLLADA floats are read as f32, as STL's are.
        assert!(
            worst < 1e-3,
            "shift {shift_m} m, unit {unit} m, Y up {y_up}: worst range difference {worst}"
        );
    }
    // A broken document names the file and where in it.
    let bad = dir.file("bad.dae");
    let text = collada(&tunnel, 0.0, 1.0, false).replace("</triangles>", "");
    std::fs::write(&bad, text).unwrap();
    let e = read_mesh(&bad).unwrap_err().to_string();
    // "expected 'triangles' tag, not 'mesh' at LINE:COLUMN"
    assert!(
        e.contains("bad.dae") && e.contains("'triangles'") && e.contains(" at "),
        "{e}"
    );
    let missing = dir.file("missing.dae");
    let text = collada(&tunnel, 0.0, 1.0, false)
        .replace("<float_array", "<floats")
        .replace("</float_array>", "</floats>");
    std::fs::write(&missing, text).unwrap();
    let e = read_mesh(&missing).unwrap_err().to_string();
    // "unexpected child element <floats> in <source> element (LINE:COLUMN)"
    assert!(
        e.contains("missing.dae") && e.contains("<floats> in <source>"),
        "{e}"
    );
    // A geometry two nodes instance would be placed once: refused, naming it.
    let twice = dir.file("twice.dae");
    let node = "<instance_geometry url=\"#tunnel-mesh\" name=\"tunnel\"/>";
    let text =
        collada(&tunnel, 0.0, 1.0, false).replace(node, &format!("{node}</node><node>{node}"));
    std::fs::write(&twice, text).unwrap();
    let e = read_mesh(&twice).unwrap_err().to_string();
    assert!(
        e.contains("twice.dae") && e.contains("#tunnel-mesh is instanced again"),
        "{e}"
    );
}

#[test]
fn a_collada_index_beyond_its_positions_or_an_instance_of_nothing_is_refused_by_line() {
    let dir = TempDir::new("dae-bad");
    let tunnel = rough_tunnel();
    let doc = collada(&tunnel, 0.0, 1.0, false);
    let line_of =
        |text: &str, what: &str| 1 + text[..text.find(what).unwrap()].matches('\n').count();
    // The refusal of `text` written as `name`.
    let refusal = |name: &str, text: &str| {
        let path = dir.file(name);
        std::fs::write(&path, text).unwrap();
        read_mesh(&path).unwrap_err().to_string()
    };
    // An index past the last vertex (mesh-loader would index out of bounds).
    let n = tunnel.mesh.vertices.len();
    let bad = doc.replacen("<p>0 ", &format!("<p>{} ", n + 5000), 1);
    let e = refusal("index.dae", &bad);
    let line = line_of(&bad, "<p>");
    assert!(
        e.contains("index.dae")
            && e.contains(&format!("<p> at line {line}"))
            && e.contains(&(n + 5000).to_string()),
        "{e}"
    );
    // A position that is not finite, by its line and its place in the array.
    let at = doc.find("<float_array").unwrap();
    let values = at + doc[at..].find('>').unwrap() + 1;
    let bad = format!("{}NaN {}", &doc[..values], &doc[values..]);
    let e = refusal("nan.dae", &bad);
    let line = line_of(&bad, "NaN");
    assert!(
        e.contains("nan.dae") && e.contains(&format!("value 1 (NaN) at line {line} is not finite")),
        "{e}"
    );
    // A node instancing a geometry the file lacks.
    let bad = doc.replace("url=\"#tunnel-mesh\"", "url=\"#nothere\"");
    let e = refusal("url.dae", &bad);
    let line = line_of(&bad, "<instance_geometry");
    assert!(
        e.contains("#nothere") && e.contains(&format!("line {line}")),
        "{e}"
    );
    // No visual scene: nothing places the geometry.
    let start = doc.find("<library_visual_scenes>").unwrap();
    let end = doc.find("</library_visual_scenes>").unwrap() + "</library_visual_scenes>".len();
    let bad = format!("{}{}", &doc[..start], &doc[end..])
        .replace("<scene><instance_visual_scene url=\"#Scene\"/></scene>", "");
    let e = refusal("noscene.dae", &bad);
    assert!(
        e.contains("no node") && e.contains("instances a geometry"),
        "{e}"
    );
}

#[test]
fn a_collada_geometry_no_node_instances_is_not_part_of_the_tunnel() {
    let dir = TempDir::new("dae-extra");
    let tunnel = rough_tunnel();
    let doc = collada(&tunnel, 40.0, 0.01, false);
    let g = &doc
        [doc.find("<geometry ").unwrap()..doc.find("</geometry>").unwrap() + "</geometry>".len()];
    let extra = g.replace("tunnel-", "extra-");
    let path = dir.file("extra.dae");
    std::fs::write(
        &path,
        doc.replace(
            "</library_geometries>",
            &format!("{extra}</library_geometries>"),
        ),
    )
    .unwrap();
    let mesh = read_mesh(&path).unwrap();
    assert_eq!(mesh.triangles.len(), tunnel.mesh.triangles.len());
    let (lo, hi) = mesh
        .vertices
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), v| {
            (lo.min(v[0]), hi.max(v[0]))
        });
    let (tlo, thi) = tunnel
        .mesh
        .vertices
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), v| {
            (lo.min(v[0]), hi.max(v[0]))
        });
    assert!(
        (lo - tlo).abs() < 1e-3 && (hi - thi).abs() < 1e-3,
        "x {lo}..{hi}, tunnel {tlo}..{thi}"
    );
}

#[test]
fn bad_files_are_clear_errors() {
    let dir = TempDir::new("bad");
    let missing = dir.file("missing.obj");
    let err = read_obj(&missing).unwrap_err();
    assert!(matches!(err, MeshImportError::Missing { .. }));
    assert!(err.to_string().contains("missing.obj"), "{err}");
    assert!(
        read_stl(&dir.file("missing.stl"))
            .unwrap_err()
            .to_string()
            .contains("missing.stl")
    );

    let empty = dir.file("empty.obj");
    std::fs::write(&empty, "# nothing\nv 0 0 0\nv 1 0 0\n").unwrap();
    let err = read_obj(&empty).unwrap_err();
    assert!(matches!(err, MeshImportError::NoTriangles { .. }), "{err}");
    assert!(err.to_string().contains("empty.obj"));

    // Each defect named with the file's own line, vertex or face.
    for (name, text, expect) in [
        (
            "malformed.obj",
            &b"v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n"[..],
            "malformed.obj, line 2: \"zero\" is not a number",
        ),
        (
            "malformed.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 x 3\n",
            "line 4: \"x\" is not a number",
        ),
        (
            "malformed.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2\n",
            "line 5: face 2 has fewer than three vertices",
        ),
        (
            "bad_index.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n",
            "bad_index.obj, line 4: face 1 refers to vertex 9",
        ),
        // The file's own vertex number and line, even after another object's vertices.
        (
            "nan.obj",
            b"o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no b\nv 0 0 0\nv NaN 0 0\nv 0 1 0\nf 4 5 6\n",
            "nan.obj, line 8: vertex 5 is not finite",
        ),
        (
            "short.obj",
            b"v 0 0 0\nv 1.0 2.0\nv 0 1 0\nf 1 2 3\n",
            "short.obj, line 2: vertex 2 has fewer than three coordinates",
        ),
        (
            "short.obj",
            b"v 0 0 0\n\x89PNG\r\n\x1a\n\x00\xff",
            "short.obj, line 2: not text",
        ),
    ] {
        let path = dir.file(name);
        std::fs::write(&path, text).unwrap();
        let err = read_obj(&path).unwrap_err().to_string();
        assert!(err.contains(expect), "{err}");
    }
    // Finite in f64, infinite in the f32 the ray caster holds.
    let nan = dir.file("nan.obj");
    std::fs::write(&nan, "v 0 0 0\nv 1 1e39 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    assert!(matches!(
        read_obj(&nan),
        Err(MeshImportError::ObjNonFiniteVertex {
            vertex: 2,
            line: 2,
            ..
        })
    ));

    let garbage = dir.file("garbage.stl");
    std::fs::write(
        &garbage,
        b"solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0\n",
    )
    .unwrap();
    let err = read_stl(&garbage).unwrap_err();
    assert!(matches!(err, MeshImportError::Malformed { .. }), "{err}");
    assert!(err.to_string().contains("garbage.stl"));
    std::fs::write(
        &garbage,
        "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   \
         vertex 0 NaN 0\n  endloop\n endfacet\nendsolid x\n",
    )
    .unwrap();
    let err = read_stl(&garbage).unwrap_err().to_string();
    assert!(
        err.contains("garbage.stl, line 6: a vertex is not finite"),
        "{err}"
    );

    let other = dir.file("mesh.ply");
    std::fs::write(&other, "ply\n").unwrap();
    assert!(matches!(
        read_mesh(&other),
        Err(MeshImportError::UnknownFormat { .. })
    ));

    let axis = dir.file("axis.csv");
    std::fs::write(&axis, "x,y,z\n0,0,0\n1,0\n").unwrap();
    let err = read_axis_csv(&axis, false).unwrap_err().to_string();
    assert!(err.contains("axis.csv") && err.contains("line 3"), "{err}");
    std::fs::write(&axis, "0,0,0\n").unwrap();
    assert!(
        read_axis_csv(&axis, false)
            .unwrap_err()
            .to_string()
            .contains("at least two")
    );
    // A point that is not finite is named by its line, after the header's.
    std::fs::write(&axis, "x,y,z\n0,0,0\ninf,0,0\n").unwrap();
    let err = read_axis_csv(&axis, false).unwrap_err().to_string();
    assert!(err.contains("line 3") && err.contains("finite"), "{err}");
}

#[test]
fn imported_axis_without_radius_and_with_coarse_points() {
    let dir = TempDir::new("axis");
    let path = dir.file("axis.csv");
    std::fs::write(&path, "# straight\n0,0,1\n10,0,1\n20,0,1\n").unwrap();
    let axis = read_axis_csv(&path, false).unwrap();
    assert_eq!(axis.samples()[1].radius_m, None);
    let q = axis.nearest(&nalgebra::Point3::new(13.0, -0.5, 1.25));
    assert!(
        (q.s_m - 13.0).abs() < 1e-9
            && (q.lateral_m + 0.5).abs() < 1e-9
            && (q.vertical_m - 0.25).abs() < 1e-9
    );
}

#[test]
fn an_axis_file_that_comes_back_to_its_start_is_a_circuit() {
    let dir = TempDir::new("axis-detect");
    let path = dir.file("axis.csv");
    // A square circuit of 40 m sides, a point every metre, not repeating the first.
    let mut ring = String::new();
    for (x0, y0, dx, dy) in [(0, 0, 1, 0), (40, 0, 0, 1), (40, 40, -1, 0), (0, 40, 0, -1)] {
        for k in 0..40 {
            ring += &format!("{},{},0\n", x0 + k * dx, y0 + k * dy);
        }
    }
    std::fs::write(&path, &ring).unwrap();
    let axis = read_axis_csv_detect(&path).unwrap();
    assert!(axis.is_closed());
    assert!((axis.length_m() - 160.0).abs() < 1.0, "{}", axis.length_m());
    // The first point written again at the end: the same circuit.
    std::fs::write(&path, format!("{ring}0,0,0\n")).unwrap();
    let again = read_axis_csv_detect(&path).unwrap();
    assert!(again.is_closed());
    assert!((again.length_m() - axis.length_m()).abs() < 1e-9);
    // An open line is open; a byte-order mark before the header is skipped.
    std::fs::write(&path, "\u{feff}x,y,z\n0,0,0\n10,0,0\n20,0,0\n30,0,0\n").unwrap();
    assert!(!read_axis_csv_detect(&path).unwrap().is_closed());
    assert!(!read_axis_csv(&path, false).unwrap().is_closed());
}
