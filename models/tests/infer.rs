//! `YawNet` (allocation-free forward): computing only what the lit pixels
//! reach is exact, and non-finite pixels reach the output. Its agreement with
//! the candle models is tested in the training crate.

use tunnel_models::YawNet;
use tunnel_models::arch::Normalisation;
use tunnel_models::testutil::{
    analytic_raster, analytic_rasters, assert_partial_equals_dense, random_sparse_image,
    save_seeded_weights, single_pixels, temp_dir, to_image,
};
use tunnel_tasks::raster::IMAGE_LEN;
use tunnel_tasks::synthetic::SyntheticTunnel;

#[test]
fn partial_inference_equals_dense_bit_for_bit() {
    let dir = temp_dir("infer-partial");
    let norm = Normalisation {
        input_scale: [0.8, 1.5, 0.6],
        output_scale_rad: 0.7,
    };
    let path = save_seeded_weights(&dir, 11, norm);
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
    let mut spread = (f32::MAX, f32::MIN);
    for img in &imgs {
        let got = net.infer(&to_image(img));
        spread = (spread.0.min(got), spread.1.max(got));
    }
    assert_partial_equals_dense(&mut net, &imgs, spread);
}

/// A non-finite pixel anywhere reaches the output (the health check then
/// rejects the estimate), on an empty image and on a real raster, and the
/// next clean image is unaffected.
#[test]
fn a_non_finite_pixel_gives_a_non_finite_output() {
    let dir = temp_dir("infer-nan");
    let path = save_seeded_weights(&dir, 5, Normalisation::default());
    let mut net = YawNet::load(&path).unwrap();
    let clean = to_image(&analytic_raster(&SyntheticTunnel::circle(2.0)));
    let want = net.infer(&clean);
    for (base, at) in [
        (vec![0.0; IMAGE_LEN], 0),
        (clean.to_vec(), 2 * 4800 + 59 * 80 + 79),
    ] {
        for bad in [f32::NAN, f32::INFINITY] {
            let mut img = base.clone();
            img[at] = bad;
            assert!(!net.infer(&to_image(&img)).is_finite(), "{bad} at {at}");
        }
    }
    assert_eq!(net.infer(&clean).to_bits(), want.to_bits());
}
