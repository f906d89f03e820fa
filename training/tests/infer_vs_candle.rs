//! `YawNet` (the flight inference of tunnel-models) against the candle
//! models on the same saved weights, and the flight loader against candle's
//! on the shipped weights.

use tunnel_models::YawNet;
use tunnel_models::arch::Normalisation;
use tunnel_models::testutil::{
    SHIPPED_OUTPUT_BITS, SHIPPED_WEIGHTS as SHIPPED, analytic_rasters, assert_partial_equals_dense,
    random_sparse_image, save_seeded_weights, shipped_test_images, single_pixels, temp_dir,
    to_image,
};
use tunnel_models::weights::load_weights;
use tunnel_tasks::raster::IMAGE_LEN;
use tunnel_training::net::{ReferenceCnn, YawCnn, batch_chwn, batch_nchw};
use tunnel_training::save::to_varmap;

#[test]
fn yawnet_matches_candle_on_many_images() {
    let dir = temp_dir("infer-match");
    let norm = Normalisation {
        input_scale: [0.8, 1.5, 0.6],
        output_scale_rad: 0.7,
    };
    let path = save_seeded_weights(&dir, 11, norm);
    let loaded = load_weights(&path).unwrap();
    let vm = to_varmap(&loaded).unwrap();
    let reference = ReferenceCnn::new(&vm).unwrap();
    let fast = YawCnn::new(&vm).unwrap();
    let mut net = YawNet::load(&path).unwrap();

    // Sparse like a raster image, plus an empty and a dense image, then the
    // images YawNet computes only partly: real rasters of analytic scans
    // (small to large tunnels, off-centre) and single lit pixels on the
    // corners and edges, where the zero border meets the lit region.
    let mut imgs: Vec<Vec<f32>> = (0..60u64)
        .map(|s| random_sparse_image(s, 300 + 20 * s as usize))
        .collect();
    imgs.push(vec![0.0; IMAGE_LEN]);
    imgs.push(random_sparse_image(999, 100_000));
    imgs.extend(analytic_rasters());
    imgs.extend(single_pixels());
    let refs: Vec<&[f32]> = imgs.iter().map(|v| v.as_slice()).collect();
    let want: Vec<f32> = reference
        .forward(&batch_nchw(&refs, &norm).unwrap())
        .unwrap()
        .to_vec1()
        .unwrap();
    let gather: Vec<f32> = fast
        .forward(&batch_chwn(&refs, &norm).unwrap())
        .unwrap()
        .to_vec1()
        .unwrap();
    let mut spread = (f32::MAX, f32::MIN);
    for (i, img) in imgs.iter().enumerate() {
        let got = net.infer(&to_image(img));
        let want_rad = want[i] * norm.output_scale_rad;
        assert!(
            (got - want_rad).abs() < 1e-4,
            "image {i}: ours {got} vs candle {want_rad}"
        );
        assert!(
            (gather[i] - want[i]).abs() < 1e-4,
            "image {i}: gather model {} vs {}",
            gather[i],
            want[i]
        );
        spread = (spread.0.min(got), spread.1.max(got));
    }
    assert_partial_equals_dense(&mut net, &imgs, spread);
}

/// The flight loader (the `safetensors` crate) reads the shipped weights bit
/// for bit as candle's loader does.
#[test]
fn the_flight_loader_reads_the_shipped_weights_as_candle_does() {
    let ours = load_weights(SHIPPED).unwrap();
    let candle = candle_core::safetensors::load(SHIPPED, &candle_core::Device::Cpu).unwrap();
    for (name, shape) in tunnel_models::arch::var_shapes() {
        let t = &candle[&name];
        assert_eq!(t.dims(), shape.as_slice(), "{name}");
        let want: Vec<u32> = t
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()
            .iter()
            .map(|v| v.to_bits())
            .collect();
        let got: Vec<u32> = ours.tensors[&name]
            .values
            .iter()
            .map(|v| v.to_bits())
            .collect();
        assert_eq!(got, want, "{name}");
    }
}

/// The shipped CNN on the flight loader: the same outputs, bit for bit, as
/// when its weights were loaded through candle, and the candle reference
/// model's within rounding.
#[test]
fn the_shipped_cnn_gives_its_outputs_bit_for_bit() {
    let loaded = load_weights(SHIPPED).unwrap();
    let norm = loaded.manifest.normalisation;
    let mut net = YawNet::new(&loaded).unwrap();
    let reference = ReferenceCnn::new(&to_varmap(&loaded).unwrap()).unwrap();
    let imgs = shipped_test_images();
    // YawNet's outputs on these images with the weights loaded through candle.
    let before = SHIPPED_OUTPUT_BITS;
    let refs: Vec<&[f32]> = imgs.iter().map(|v| v.as_slice()).collect();
    let want: Vec<f32> = reference
        .forward(&batch_nchw(&refs, &norm).unwrap())
        .unwrap()
        .to_vec1()
        .unwrap();
    for (i, img) in imgs.iter().enumerate() {
        let got = net.infer_raw(&to_image(img));
        assert_eq!(got.to_bits(), before[i], "image {i}: {got}");
        let calibrated = net.output_map().apply(got).to_bits();
        assert_eq!(net.infer(&to_image(img)).to_bits(), calibrated);
        assert_eq!(net.infer_dense(&to_image(img)).to_bits(), calibrated);
        let want_rad = want[i] * norm.output_scale_rad;
        assert!(
            (got - want_rad).abs() < 1e-4,
            "image {i}: {got} vs {want_rad}"
        );
    }
}
