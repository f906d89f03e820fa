//! Weights saved from candle load through the flight loader bit for bit, and
//! the test weights of tunnel-models are the seeded init of this crate.

use tunnel_models::arch::{ARCH_VERSION, Normalisation, var_shapes};
use tunnel_models::testutil::{seeded_tensors, temp_dir};
use tunnel_models::weights::{Manifest, TrainingInfo, load_weights};
use tunnel_training::init::init_varmap;
use tunnel_training::save::{save_weights, to_varmap};

fn values(vm: &candle_nn::VarMap, name: &str) -> Vec<u32> {
    let data = vm.data().lock().unwrap();
    let v: Vec<f32> = data[name]
        .as_tensor()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    v.iter().map(|x| x.to_bits()).collect()
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn saved_weights_load_bit_for_bit_with_their_manifest() {
    let dir = temp_dir("train-w-roundtrip");
    let norm = Normalisation {
        input_scale: [1.0, 0.5, 2.0],
        output_scale_rad: 0.5,
    };
    let vm = init_varmap(21).unwrap();
    let path = dir.join("yaw_cnn.safetensors");
    let info = TrainingInfo {
        init_seed: 21,
        ..Default::default()
    };
    save_weights(&vm, &path, &Manifest::new(norm, info)).unwrap();
    let size = std::fs::metadata(&path).unwrap().len();
    assert!((100_000..130_000).contains(&size), "{size} bytes");
    let w = load_weights(&path).unwrap();
    assert_eq!(w.manifest.arch_version, ARCH_VERSION);
    assert_eq!(w.manifest.normalisation, norm);
    assert_eq!(w.manifest.training.init_seed, 21);
    let back = to_varmap(&w).unwrap();
    for (name, _) in var_shapes() {
        assert_eq!(
            bits(&w.values(&name).unwrap()),
            values(&vm, &name),
            "{name}"
        );
        assert_eq!(values(&back, &name), values(&vm, &name), "{name}");
    }
}

#[test]
fn the_test_weights_are_the_seeded_init() {
    for seed in [1, 5, 11] {
        let vm = init_varmap(seed).unwrap();
        let t = seeded_tensors(seed);
        for (name, shape) in var_shapes() {
            assert_eq!(t[&name].shape, shape);
            assert_eq!(bits(&t[&name].values), values(&vm, &name), "{seed} {name}");
        }
    }
}
