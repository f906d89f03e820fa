//! RMSProp (PyTorch's non-centred form, no momentum, no weight decay) as a
//! `candle_nn::Optimizer` over `VarMap` variables:
//! `sq ← α·sq + (1−α)·g²`, `θ ← θ − lr·g / (√sq + ε)`.

use candle_core::backprop::GradStore;
use candle_core::{Result, Tensor, Var};
use candle_nn::Optimizer;

/// RMSProp hyper-parameters; the defaults are PyTorch's except `lr`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RmsPropConfig {
    /// Learning rate.
    pub lr: f64,
    /// Smoothing constant α of the squared-gradient average.
    pub alpha: f64,
    /// Term ε added to the denominator.
    pub eps: f64,
}

impl Default for RmsPropConfig {
    fn default() -> Self {
        Self {
            lr: 1e-3,
            alpha: 0.99,
            eps: 1e-8,
        }
    }
}

/// The optimizer state: each variable with its running squared gradient.
pub struct RmsProp {
    vars: Vec<(Var, Tensor)>,
    cfg: RmsPropConfig,
}

impl Optimizer for RmsProp {
    type Config = RmsPropConfig;

    fn new(vars: Vec<Var>, cfg: RmsPropConfig) -> Result<Self> {
        let vars = vars
            .into_iter()
            .filter(|v| v.dtype().is_float())
            .map(|v| {
                let sq = v.zeros_like()?;
                Ok((v, sq))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { vars, cfg })
    }

    fn step(&mut self, grads: &GradStore) -> Result<()> {
        let RmsPropConfig { lr, alpha, eps } = self.cfg;
        for (var, sq) in self.vars.iter_mut() {
            if let Some(g) = grads.get(var.as_tensor()) {
                // Gradients carry their op graph (they are computed from the
                // variables): detach, or each step's running average would
                // keep every earlier step's whole graph alive.
                let g = g.detach();
                let new_sq = ((&*sq * alpha)? + (g.sqr()? * (1.0 - alpha))?)?.detach();
                let denom = (new_sq.sqrt()? + eps)?;
                let update = ((&g / denom)? * lr)?;
                var.set(&var.as_tensor().sub(&update)?)?;
                *sq = new_sq;
            }
        }
        Ok(())
    }

    fn learning_rate(&self) -> f64 {
        self.cfg.lr
    }

    fn set_learning_rate(&mut self, lr: f64) {
        self.cfg.lr = lr;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    #[test]
    fn first_step_matches_the_formula() {
        // With sq = 0: sq1 = (1−α)g², step = lr·g/(√(1−α)|g| + ε).
        let v = Var::from_slice(&[1.0f32, -2.0], 2, &Device::Cpu).unwrap();
        let mut opt = RmsProp::new(vec![v.clone()], RmsPropConfig::default()).unwrap();
        let loss = v.as_tensor().sqr().unwrap().sum_all().unwrap(); // g = 2θ
        opt.backward_step(&loss).unwrap();
        let got: Vec<f32> = v.as_tensor().to_vec1().unwrap();
        let expect = |th: f64| {
            let g = 2.0 * th;
            th - 1e-3 * g / ((0.01f64).sqrt() * g.abs() + 1e-8)
        };
        assert!((got[0] as f64 - expect(1.0)).abs() < 1e-6);
        assert!((got[1] as f64 - expect(-2.0)).abs() < 1e-6);
    }

    #[test]
    fn state_does_not_keep_the_graph() {
        let v = Var::from_slice(&[1.0f32, 2.0], 2, &Device::Cpu).unwrap();
        let mut opt = RmsProp::new(vec![v.clone()], RmsPropConfig::default()).unwrap();
        for _ in 0..3 {
            let loss = v.as_tensor().sqr().unwrap().sum_all().unwrap();
            opt.backward_step(&loss).unwrap();
        }
        // A running average with a graph would be tracked (have an op).
        assert!(opt.vars.iter().all(|(_, sq)| !sq.track_op()));
    }

    #[test]
    fn minimises_a_quadratic() {
        let v = Var::from_slice(&[3.0f32, -1.5, 0.7], 3, &Device::Cpu).unwrap();
        let cfg = RmsPropConfig {
            lr: 0.01,
            ..Default::default()
        };
        let mut opt = RmsProp::new(vec![v.clone()], cfg).unwrap();
        for _ in 0..1000 {
            let loss = v.as_tensor().sqr().unwrap().sum_all().unwrap();
            opt.backward_step(&loss).unwrap();
        }
        let got: Vec<f32> = v.as_tensor().to_vec1().unwrap();
        assert!(got.iter().all(|x| x.abs() < 0.05), "{got:?}");
    }
}
