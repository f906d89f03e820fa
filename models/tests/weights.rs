//! Weights on disk: save/load round trip and clear errors naming the file.

use std::collections::HashMap;

use tunnel_models::YawNet;
use tunnel_models::arch::{ARCH_VERSION, Normalisation, var_shapes};
use tunnel_models::testutil::{save_seeded_weights, seeded_tensors, temp_dir, write_tensors};
use tunnel_models::weights::{
    Manifest, WeightTensor, WeightsError, load_weights, manifest_path, sha256_hex, write_manifest,
};

#[test]
fn round_trip_keeps_values_and_manifest() {
    let dir = temp_dir("w-roundtrip");
    let norm = Normalisation {
        input_scale: [1.0, 0.5, 2.0],
        output_scale_rad: 0.5,
    };
    let path = save_seeded_weights(&dir, 21, norm);
    let size = std::fs::metadata(&path).unwrap().len();
    assert!((100_000..130_000).contains(&size), "{size} bytes");
    let w = load_weights(&path).unwrap();
    assert_eq!(w.manifest.arch_version, ARCH_VERSION);
    assert_eq!(w.manifest.normalisation, norm);
    assert_eq!(w.manifest.training.init_seed, 21);
    let want = seeded_tensors(21);
    for (name, _) in var_shapes() {
        assert_eq!(w.values(&name).unwrap(), want[&name].values, "{name}");
    }
}

/// Rewrites `path` with the variables of `save_seeded_weights(.., 1, ..)`
/// as `edit` leaves them, and its manifest with the new file's hash.
fn rewrite_tensors(path: &std::path::Path, edit: impl FnOnce(&mut HashMap<String, WeightTensor>)) {
    let mut t = seeded_tensors(1);
    edit(&mut t);
    write_tensors(path, &t);
    write_manifest(path, &read_manifest(path)).unwrap();
}

fn read_manifest(weights: &std::path::Path) -> Manifest {
    serde_json::from_str(&std::fs::read_to_string(manifest_path(weights)).unwrap()).unwrap()
}

#[test]
fn weights_that_are_not_the_manifest_s_are_refused() {
    let dir = temp_dir("w-hash");
    let path = save_seeded_weights(&dir, 1, Normalisation::default());
    let manifest = read_manifest(&path);
    assert_eq!(manifest.sha256, sha256_hex(&std::fs::read(&path).unwrap()));
    assert!(load_weights(&path).is_ok());
    // One value changed, shapes intact: only the hash can tell.
    let mut t = seeded_tensors(1);
    t.get_mut("l4.bias").unwrap().values[0] += 0.5;
    write_tensors(&path, &t);
    let e = load_weights(&path).err().unwrap();
    assert!(matches!(&e, WeightsError::HashMismatch { .. }), "{e}");
    assert!(e.to_string().contains(&manifest.sha256), "{e}");
    // A manifest without a hash is refused, naming the manifest.
    let unhashed = Manifest {
        sha256: String::new(),
        ..manifest
    };
    std::fs::write(
        manifest_path(&path),
        serde_json::to_string(&unhashed).unwrap(),
    )
    .unwrap();
    let e = load_weights(&path).err().unwrap();
    assert!(
        matches!(&e, WeightsError::NoHash { path } if path.ends_with("yaw_cnn.json")),
        "{e}"
    );
}

#[test]
fn weights_holding_a_non_finite_value_are_refused_naming_the_tensor() {
    // Training that diverged writes NaN weights with a hash that matches them.
    let dir = temp_dir("w-nan");
    let path = save_seeded_weights(&dir, 1, Normalisation::default());
    for bad in [f32::NAN, f32::INFINITY] {
        rewrite_tensors(&path, |t| t.get_mut("l4.bias").unwrap().values[0] = bad);
        let e = load_weights(&path).err().unwrap();
        assert!(
            matches!(&e, WeightsError::NonFinite { name, count: 1, .. } if name == "l4.bias"),
            "{e}"
        );
    }
}

fn zeros(shape: &[usize]) -> WeightTensor {
    WeightTensor {
        shape: shape.to_vec(),
        values: vec![0.0; shape.iter().product()],
    }
}

#[test]
fn missing_files_are_named() {
    let dir = temp_dir("w-missing");
    let e = load_weights(dir.join("none.safetensors")).err().unwrap();
    assert!(
        matches!(&e, WeightsError::Missing(p) if p.ends_with("none.safetensors")),
        "{e}"
    );
    let path = save_seeded_weights(&dir, 1, Normalisation::default());
    std::fs::remove_file(manifest_path(&path)).unwrap();
    let e = YawNet::load(&path).err().unwrap();
    assert!(
        matches!(&e, WeightsError::MissingManifest { path: w, manifest }
            if w == &path && manifest.ends_with("yaw_cnn.json")),
        "{e}"
    );
    // The message names the file given and calls the missing one its manifest.
    let text = e.to_string();
    assert!(
        text.contains("yaw_cnn.json") && text.contains("its manifest"),
        "{text}"
    );
    assert!(
        text.starts_with(&format!("weights file {}", path.display())),
        "{text}"
    );
}

#[test]
fn wrong_version_is_refused() {
    let dir = temp_dir("w-version");
    let path = save_seeded_weights(&dir, 1, Normalisation::default());
    let m = manifest_path(&path);
    let text = std::fs::read_to_string(&m).unwrap();
    let needle = format!("\"arch_version\": {ARCH_VERSION}");
    assert!(text.contains(&needle));
    std::fs::write(&m, text.replace(&needle, "\"arch_version\": 99")).unwrap();
    let e = load_weights(&path).err().unwrap();
    assert!(matches!(e, WeightsError::Version { found: 99, .. }), "{e}");
    assert!(e.to_string().contains("yaw_cnn.json"));
    std::fs::write(&m, "{ not json").unwrap();
    assert!(matches!(
        load_weights(&path),
        Err(WeightsError::Manifest { .. })
    ));
}

#[test]
fn wrong_or_missing_tensors_are_named() {
    let dir = temp_dir("w-shapes");
    let path = save_seeded_weights(&dir, 1, Normalisation::default());
    rewrite_tensors(&path, |t| {
        t.insert("c2.weight".into(), zeros(&[16, 8, 5, 5]));
    });
    let e = load_weights(&path).err().unwrap();
    match &e {
        WeightsError::Shape {
            name,
            found,
            expected,
            ..
        } => {
            assert_eq!(name, "c2.weight");
            assert_eq!(found, &vec![16, 8, 5, 5]);
            assert_eq!(expected, &vec![16, 8, 3, 3]);
        }
        other => panic!("unexpected {other}"),
    }
    assert!(e.to_string().contains("yaw_cnn.safetensors"));
    rewrite_tensors(&path, |t| {
        t.insert("c2.weight".into(), zeros(&[16, 8, 3, 3]));
        t.remove("l3.bias");
    });
    let e = load_weights(&path).err().unwrap();
    assert!(
        matches!(&e, WeightsError::MissingTensor { name, .. } if name == "l3.bias"),
        "{e}"
    );
    std::fs::write(&path, b"garbage").unwrap();
    write_manifest(&path, &read_manifest(&path)).unwrap();
    assert!(matches!(
        load_weights(&path),
        Err(WeightsError::Safetensors { .. })
    ));
}

#[test]
fn absurd_calibrations_in_the_manifest_are_refused_naming_it() {
    use tunnel_models::calibration::Calibration;
    let dir = temp_dir("w-calibration");
    let path = save_seeded_weights(&dir, 1, Normalisation::default());
    let with = |raw: &[f64], psi: &[f64]| {
        let manifest = Manifest {
            calibration: Some(Calibration {
                raw_rad: raw.to_vec(),
                psi_rad: psi.to_vec(),
                ..Default::default()
            }),
            ..read_manifest(&path)
        };
        write_manifest(&path, &manifest).unwrap();
    };
    // A sound map loads, and the network reports through it.
    with(&[0.0, 0.1, 0.5], &[0.0, 0.15, 0.55]);
    let mut net = YawNet::load(&path).unwrap();
    let img = Box::new([0.0f32; tunnel_tasks::raster::IMAGE_LEN]);
    let raw = net.infer_raw(&img);
    assert_eq!(net.infer(&img), net.output_map().apply(raw));
    assert!(!net.output_map().is_identity());
    // Not monotone, flat, or from elsewhere than the origin: refused on load.
    for (raw, psi, says) in [
        (&[0.0, 0.1, 0.05][..], &[0.0, 0.1, 0.2][..], "segment 1"),
        (&[0.0, 0.1, 0.2][..], &[0.0, 0.1, 0.1][..], "segment 1"),
        (&[0.0, 0.1][..], &[0.0, 2.0][..], "slope 20"),
        (&[0.1, 0.2][..], &[0.0, 0.2][..], "start at 0"),
        (&[0.0][..], &[0.0][..], "2 to 16"),
    ] {
        with(raw, psi);
        let e = YawNet::load(&path)
            .err()
            .expect("absurd calibration loaded");
        assert!(matches!(e, WeightsError::Calibration { .. }), "{e}");
        let msg = e.to_string();
        assert!(msg.contains("yaw_cnn.json") && msg.contains(says), "{msg}");
    }
    // Non-finite knots cannot even be written as JSON numbers: null or an
    // out-of-range number is a manifest that does not parse.
    with(&[0.0, 0.1], &[0.0, 0.1]);
    let m = manifest_path(&path);
    let text = std::fs::read_to_string(&m).unwrap();
    for bad in ["null", "1e999"] {
        let edited = text.replacen(
            "\"psi_rad\": [\n      0.0,",
            &format!("\"psi_rad\": [\n      {bad},"),
            1,
        );
        assert_ne!(edited, text, "the manifest holds the knots as written");
        std::fs::write(&m, edited).unwrap();
        let e = load_weights(&path).err().expect("non-finite knot loaded");
        assert!(matches!(e, WeightsError::Manifest { .. }), "{bad}: {e}");
    }
    std::fs::write(&m, &text).unwrap();
    // Without a calibration the network's raw output is reported as it is.
    with(&[0.0, 0.1], &[0.0, 0.1]);
    let mut manifest = read_manifest(&path);
    manifest.calibration = None;
    write_manifest(&path, &manifest).unwrap();
    assert!(!std::fs::read_to_string(&m).unwrap().contains("calibration"));
    let mut net = YawNet::load(&path).unwrap();
    assert!(net.output_map().is_identity());
    assert_eq!(net.infer(&img), net.infer_raw(&img));
}
