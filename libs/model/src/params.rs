//! Named, seeded parameters: the model's variables in a fixed order.

use std::collections::BTreeMap;

use candle_core::{Device, Result, Tensor, Var};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The trainable variables by name, in name order (the optimizer and the weights file use it).
#[derive(Debug, Default)]
pub struct ParamSet {
    vars: BTreeMap<String, Var>,
    shapes: BTreeMap<String, Vec<usize>>,
    /// Record names and shapes only: no storage, no random draws.
    dry: bool,
}

impl ParamSet {
    /// A new variable of `shape`, uniform in ±`bound` from `rng` (zeros where `bound` is 0).
    pub(crate) fn uniform(
        &mut self,
        name: String,
        shape: &[usize],
        bound: f32,
        rng: &mut ChaCha8Rng,
    ) -> Result<Tensor> {
        if self.shapes.insert(name.clone(), shape.to_vec()).is_some() {
            candle_core::bail!("parameter `{name}` defined twice")
        }
        if self.dry {
            return Tensor::zeros(0, candle_core::DType::F32, &Device::Cpu);
        }
        let len = shape.iter().product();
        let data: Vec<f32> = if bound > 0.0 {
            (0..len).map(|_| rng.random_range(-bound..bound)).collect()
        } else {
            vec![0.0; len]
        };
        let var = Var::from_vec(data, shape, &Device::Cpu)?;
        let t = var.as_tensor().clone();
        self.vars.insert(name, var);
        Ok(t)
    }

    /// A linear layer `in → out` with PyTorch's default bound 1/√in on the weight, zero bias.
    pub(crate) fn linear(
        &mut self,
        name: &str,
        inputs: usize,
        outputs: usize,
        bias: bool,
        rng: &mut ChaCha8Rng,
    ) -> Result<Linear> {
        let bound = 1.0 / (inputs.max(1) as f32).sqrt();
        let weight = self.uniform(format!("{name}.weight"), &[inputs, outputs], bound, rng)?;
        let bias = if bias {
            Some(self.uniform(format!("{name}.bias"), &[outputs], 0.0, rng)?)
        } else {
            None
        };
        Ok(Linear { weight, bias })
    }

    /// A set that records the names and shapes of what a model would create, allocating nothing.
    pub(crate) fn dry() -> Self {
        Self {
            dry: true,
            ..Self::default()
        }
    }

    /// Shapes of the parameters by name.
    pub fn shapes(&self) -> &BTreeMap<String, Vec<usize>> {
        &self.shapes
    }

    /// The variables by name.
    pub fn vars(&self) -> &BTreeMap<String, Var> {
        &self.vars
    }

    /// Number of scalar parameters.
    pub fn count(&self) -> usize {
        self.shapes
            .values()
            .map(|s| s.iter().product::<usize>())
            .sum()
    }
}

/// `y = x W + b` with `W` stored as [in, out].
#[derive(Debug, Clone)]
pub struct Linear {
    weight: Tensor,
    bias: Option<Tensor>,
}

impl Linear {
    /// Applies the layer to `x` [rows, in] → [rows, out].
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let y = x.matmul(&self.weight)?;
        match &self.bias {
            Some(b) => y.broadcast_add(b),
            None => Ok(y),
        }
    }
}
