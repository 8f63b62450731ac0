//! Neighbourhood max-pool of a set-abstraction layer as one fused candle op (forward and backward).
//!
//! `out[i, c] = max_j u[n_j, c]` over node `i`'s neighbours. Composed of a gather and a max this
//! materialises a `nodes × k × hidden` tensor per layer; fused, it reads `u` in place.

use std::sync::Arc;

use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

/// The fused max-pool; the neighbour lists travel with it.
#[derive(Debug, Clone)]
pub struct NeighbourMax {
    neighbours: Arc<[u32]>,
    k: usize,
}

impl NeighbourMax {
    /// The op over `nodes × k` neighbour indices (each below `neighbours.len() / k`).
    pub fn new(neighbours: &[u32], k: usize) -> Result<Self> {
        if k == 0 || !neighbours.len().is_multiple_of(k) {
            candle_core::bail!(
                "neighbour-max: {} neighbour entries for k = {k}",
                neighbours.len()
            )
        }
        let nodes = neighbours.len() / k;
        if neighbours.iter().any(|&n| n as usize >= nodes) {
            candle_core::bail!("neighbour-max: a neighbour index is out of range for {nodes} nodes")
        }
        Ok(Self {
            neighbours: Arc::from(neighbours),
            k,
        })
    }

    fn dims(&self, shape: &Shape) -> Result<(usize, usize)> {
        let (nodes, hidden) = shape.dims2()?;
        // Every index is below `neighbours.len() / k` (checked in `new`), so below `nodes`.
        if self.neighbours.len() != nodes * self.k {
            candle_core::bail!(
                "neighbour-max: {nodes} nodes, {} neighbour entries for k = {}",
                self.neighbours.len(),
                self.k
            )
        }
        Ok((nodes, hidden))
    }

    /// Per output entry, the neighbour whose value is the maximum (the first among equals).
    fn argmax(&self, u: &[f32], nodes: usize, hidden: usize) -> Vec<u32> {
        let mut arg = vec![0u32; nodes * hidden];
        let mut best = vec![f32::NEG_INFINITY; hidden];
        for i in 0..nodes {
            best.fill(f32::NEG_INFINITY);
            let row = &mut arg[i * hidden..(i + 1) * hidden];
            for &n in &self.neighbours[i * self.k..(i + 1) * self.k] {
                let un = &u[n as usize * hidden..(n as usize + 1) * hidden];
                for ((b, a), &v) in best.iter_mut().zip(row.iter_mut()).zip(un) {
                    if v > *b {
                        *b = v;
                        *a = n;
                    }
                }
            }
        }
        arg
    }
}

impl CustomOp1 for NeighbourMax {
    fn name(&self) -> &'static str {
        "neighbour-max"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let (nodes, hidden) = self.dims(layout.shape())?;
        let u = match layout.contiguous_offsets() {
            Some((start, end)) => &storage.as_slice::<f32>()?[start..end],
            None => candle_core::bail!("neighbour-max: input is not contiguous"),
        };
        let mut out = vec![f32::NEG_INFINITY; nodes * hidden];
        for (i, o) in out.chunks_exact_mut(hidden).enumerate() {
            for &n in &self.neighbours[i * self.k..(i + 1) * self.k] {
                let un = &u[n as usize * hidden..(n as usize + 1) * hidden];
                for (oc, &v) in o.iter_mut().zip(un) {
                    *oc = if v > *oc { v } else { *oc };
                }
            }
        }
        Ok((CpuStorage::F32(out), layout.shape().clone()))
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad: &Tensor) -> Result<Option<Tensor>> {
        let (nodes, hidden) = self.dims(arg.shape())?;
        let u = arg.flatten_all()?.to_vec1::<f32>()?;
        let g = grad.flatten_all()?.to_vec1::<f32>()?;
        let winners = self.argmax(&u, nodes, hidden);
        let mut gu = vec![0.0f32; nodes * hidden];
        for i in 0..nodes {
            for c in 0..hidden {
                gu[winners[i * hidden + c] as usize * hidden + c] += g[i * hidden + c];
            }
        }
        Ok(Some(Tensor::from_vec(gu, arg.shape(), arg.device())?))
    }
}

/// Fused neighbourhood max: `u` [nodes, hidden] → [nodes, hidden].
pub fn neighbour_max(u: &Tensor, op: &NeighbourMax) -> Result<Tensor> {
    u.contiguous()?
        .apply_op1_arc(Arc::new(Box::new(op.clone())))
}

/// The same max composed of candle ops (gather, max): the reference.
pub fn neighbour_max_reference(u: &Tensor, op: &NeighbourMax) -> Result<Tensor> {
    let (nodes, hidden) = u.dims2()?;
    let idx = Tensor::from_slice(&op.neighbours, op.neighbours.len(), u.device())?;
    u.index_select(&idx, 0)?
        .reshape((nodes, op.k, hidden))?
        .max(1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::KnnGraph;
    use candle_core::{DType, Device, Var};
    use rand::{Rng, SeedableRng};

    fn case(seed: u64, n: usize, k: usize, hidden: usize) -> (Var, NeighbourMax) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let points: Vec<[f32; 3]> = (0..n)
            .map(|_| [rng.random(), rng.random(), rng.random()])
            .collect();
        let g = KnnGraph::of_cloud(&points, k);
        let u: Vec<f32> = (0..n * hidden)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        (
            Var::from_vec(u, (n, hidden), &Device::Cpu).unwrap(),
            NeighbourMax::new(&g.neighbours, k).unwrap(),
        )
    }

    #[test]
    fn fused_max_matches_the_op_by_op_version_forward_and_backward() {
        let (u, op) = case(1, 120, 6, 20);
        let w = Tensor::randn(0f32, 1.0, (120, 20), &Device::Cpu).unwrap();
        let fused = neighbour_max(&u, &op).unwrap();
        let reference = neighbour_max_reference(&u, &op).unwrap();
        assert_eq!(
            fused.to_vec2::<f32>().unwrap(),
            reference.to_vec2::<f32>().unwrap()
        );
        let gf = (fused * &w).unwrap().sum_all().unwrap().backward().unwrap();
        let gr = (reference * &w)
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        let (a, b) = (gf.get(&u).unwrap(), gr.get(&u).unwrap());
        let diff = (a - b)
            .unwrap()
            .abs()
            .unwrap()
            .flatten_all()
            .unwrap()
            .max(0)
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        assert!(diff < 1e-5, "gradient differs by {diff}");
    }

    #[test]
    fn fused_max_gradient_matches_finite_differences() {
        let (u, op) = case(2, 16, 4, 5);
        let w = Tensor::randn(0f32, 1.0, (16, 5), &Device::Cpu).unwrap();
        let loss = |u: &Tensor| -> f64 {
            let out = neighbour_max(u, &op).unwrap().to_dtype(DType::F64).unwrap();
            (out * w.to_dtype(DType::F64).unwrap())
                .unwrap()
                .sum_all()
                .unwrap()
                .to_scalar::<f64>()
                .unwrap()
        };
        let grads = (neighbour_max(&u, &op).unwrap() * &w)
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        let analytic = grads
            .get(&u)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let base = u.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        // ε far below the gaps between the random values, so no perturbation changes a winner.
        let eps = 1e-4f32;
        for idx in 0..base.len() {
            let eval = |delta: f32| {
                let mut v = base.clone();
                v[idx] += delta;
                loss(&Tensor::from_vec(v, (16, 5), &Device::Cpu).unwrap())
            };
            let numeric = (eval(eps) - eval(-eps)) / (2.0 * f64::from(eps));
            let a = f64::from(analytic[idx]);
            assert!(
                (numeric - a).abs() < 1e-2 * (1.0 + a.abs()),
                "u[{idx}]: {a} vs {numeric}"
            );
        }
    }
}
