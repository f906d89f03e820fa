//! The shipped CNN run `N` times on one image on one code path, printing its
//! output: the workload whose instructions `scripts/aarch64 count` counts
//! under qemu (the count of `N = 3` less that of `N = 1`, halved, is one
//! inference; loading and the image cancel out).
//!
//! `cargo run --release -p tunnel-models --example infer_repeat -- PATH N sparse|dense`
//! with PATH `portable`, `avx2-fma` or `neon`; the image is the raster of an
//! analytic scan in a 2 m tunnel, `dense` computes every pixel (the worst case).

use tunnel_models::testutil::{SHIPPED_WEIGHTS, analytic_raster, to_image};
use tunnel_models::{CodePath, YawNet};
use tunnel_tasks::synthetic::SyntheticTunnel;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [path, n, mode] = args.as_slice() else {
        return Err("usage: infer_repeat PATH N sparse|dense".into());
    };
    let path = CodePath::from_name(path).ok_or("PATH: portable, avx2-fma or neon")?;
    let n: u32 = n.parse()?;
    let dense = match mode.as_str() {
        "sparse" => false,
        "dense" => true,
        _ => return Err("the image: sparse or dense".into()),
    };
    let mut net = YawNet::load(SHIPPED_WEIGHTS)?;
    net.set_code_path(path)?;
    let tunnel = SyntheticTunnel::horseshoe(2.0, 1.2).with_offset(0.5, -0.3);
    let img = to_image(&analytic_raster(&tunnel));
    let mut psi_d_rad = 0.0;
    for _ in 0..n {
        psi_d_rad = if dense {
            net.infer_dense(&img)
        } else {
            net.infer(&img)
        };
    }
    println!("{} {n} {mode}: psi_d = {psi_d_rad} rad", path.name());
    Ok(())
}
