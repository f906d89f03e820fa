//! Seeded, reproducible weight initialisation (candle's CPU device cannot be
//! seeded, so the tensors are drawn here and handed to a `VarMap`).

use candle_core::{Device, Tensor, Var};
use candle_nn::VarMap;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use tunnel_models::arch::var_shapes;

/// Builds a `VarMap` holding every variable of the network, drawn from a
/// ChaCha8 generator seeded with `seed`: PyTorch's default
/// `U(−1/√fan_in, 1/√fan_in)` for weights and biases alike.
pub fn init_varmap(seed: u64) -> candle_core::Result<VarMap> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let vm = VarMap::new();
    {
        let mut data = vm
            .data()
            .lock()
            .map_err(|_| candle_core::Error::Msg("VarMap lock poisoned".into()))?;
        let shapes = var_shapes();
        // The fan-in of a bias is the fan-in of the weight just before it.
        let mut fan_in = 1usize;
        for (name, shape) in shapes {
            if name.ends_with(".weight") {
                fan_in = shape[1..].iter().product();
            }
            let bound = 1.0 / (fan_in as f32).sqrt();
            let n: usize = shape.iter().product();
            let values: Vec<f32> = (0..n).map(|_| rng.random_range(-bound..bound)).collect();
            let t = Tensor::from_vec(values, shape.as_slice(), &Device::Cpu)?;
            data.insert(name, Var::from_tensor(&t)?);
        }
    }
    Ok(vm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_weights_other_seed_differs() {
        let a = init_varmap(7).unwrap();
        let b = init_varmap(7).unwrap();
        let c = init_varmap(8).unwrap();
        let get = |vm: &VarMap| -> Vec<f32> {
            let d = vm.data().lock().unwrap();
            d["c2.weight"]
                .as_tensor()
                .flatten_all()
                .unwrap()
                .to_vec1()
                .unwrap()
        };
        assert_eq!(get(&a), get(&b));
        assert_ne!(get(&a), get(&c));
        let w = get(&a);
        let bound = 1.0 / 72f32.sqrt();
        assert!(w.iter().all(|v| v.abs() <= bound));
    }
}
