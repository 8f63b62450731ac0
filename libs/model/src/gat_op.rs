//! Neighbour attention of a GAT layer as one fused candle op (forward and backward).
//!
//! For node `i`, head `h` and its neighbours `n_j`:
//! `e_j = leaky(s_src[i,h] + s_dst[n_j,h])`, `α = softmax_j(e)`, `out[i,h] = Σ_j α_j x[n_j,h]`,
//! where `x[·,h]` is the head's slice of the features. Composed of gather ops this materialises a
//! `nodes × k × hidden` tensor per layer; fused, it reads `x` in place.

use std::sync::Arc;

use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};

/// Slope of the LeakyReLU on the attention scores (GAT's 0.2).
pub const ATTENTION_SLOPE: f32 = 0.2;

/// The fused attention op; the neighbour lists travel with it.
#[derive(Debug, Clone)]
pub struct GatAttention {
    neighbours: Arc<[u32]>,
    k: usize,
    heads: usize,
    slope: f32,
}

struct Dims {
    nodes: usize,
    hidden: usize,
    d: usize,
}

/// Nodes per parallel work item.
const CHUNK: usize = 64;

/// Whether to run the kernels on the calling thread: with a one-thread pool, handing the work to
/// it only adds a wake-up.
fn inline() -> bool {
    rayon::current_num_threads() <= 1
}

/// `e^x` for `x ≤ 0` to about 2e-7 relative, in plain arithmetic so that loops over it vectorise.
#[inline(always)]
fn exp_nonpositive(x: f32) -> f32 {
    const MAGIC: f32 = 12_582_912.0; // 1.5 · 2^23: adding it rounds to an integer
    let t = x.max(-87.0) * std::f32::consts::LOG2_E;
    let shifted = t + MAGIC;
    let r = shifted - MAGIC;
    let i = (shifted.to_bits() as i32).wrapping_sub(MAGIC.to_bits() as i32);
    let f = (t - r) * std::f32::consts::LN_2; // |f| ≤ ln2 / 2
    let p = 1.0
        + f * (1.0
            + f * (0.5
                + f * (1.0 / 6.0 + f * (1.0 / 24.0 + f * (1.0 / 120.0 + f * (1.0 / 720.0))))));
    f32::from_bits((p.to_bits() as i32).wrapping_add(i << 23) as u32)
}

/// `Σ_j a_j x[n_j, c..c+W]` over the neighbours `nbr` with weights `a`.
#[inline(always)]
fn gather_sum<const W: usize>(
    nbr: &[u32],
    a: &[f32],
    x: &[f32],
    hidden: usize,
    c: usize,
) -> [f32; W] {
    let mut acc = [0.0f32; W];
    for (&n, &w) in nbr.iter().zip(a) {
        let at = n as usize * hidden + c;
        let xb = &x[at..at + W];
        for t in 0..W {
            acc[t] += w * xb[t];
        }
    }
    acc
}

/// `y += a x`, in blocks of 8 so that it compiles to whole vector registers.
#[inline(always)]
fn axpy(a: f32, x: &[f32], y: &mut [f32]) {
    let mut xs = x.chunks_exact(8);
    let mut ys = y.chunks_exact_mut(8);
    for (yb, xb) in (&mut ys).zip(&mut xs) {
        for t in 0..8 {
            yb[t] += a * xb[t];
        }
    }
    for (yc, xc) in ys.into_remainder().iter_mut().zip(xs.remainder()) {
        *yc += a * xc;
    }
}

/// Calls `self.kernel(args)` through its AVX2 build where the CPU has AVX2.
macro_rules! with_best_isa {
    ($self:ident . $kernel:ident ( $($arg:expr),* )) => {{
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                unsafe { avx2::$kernel($self, $($arg),*) }
            } else {
                $self.$kernel($($arg),*)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $self.$kernel($($arg),*)
        }
    }};
}

impl GatAttention {
    /// The op over `nodes × k` neighbour indices (each below `neighbours.len() / k`).
    pub fn new(neighbours: &[u32], k: usize, heads: usize, slope: f32) -> Result<Self> {
        if k == 0 || heads == 0 || !neighbours.len().is_multiple_of(k) {
            candle_core::bail!(
                "gat-attention: {} neighbour entries for k = {k}, {heads} heads",
                neighbours.len()
            )
        }
        let nodes = neighbours.len() / k;
        if neighbours.iter().any(|&n| n as usize >= nodes) {
            candle_core::bail!("gat-attention: a neighbour index is out of range for {nodes} nodes")
        }
        Ok(Self {
            neighbours: Arc::from(neighbours),
            k,
            heads,
            slope,
        })
    }

    /// Neighbours per node.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The neighbour lists, `k` per node.
    pub fn neighbours(&self) -> &[u32] {
        &self.neighbours
    }

    fn dims(&self, x: &Shape, s_src: &Shape, s_dst: &Shape) -> Result<Dims> {
        let (nodes, hidden) = x.dims2()?;
        if s_src.dims2()? != (nodes, self.heads) || s_dst.dims2()? != (nodes, self.heads) {
            candle_core::bail!(
                "gat-attention: scores {s_src:?} / {s_dst:?} do not match {x:?}, {} heads",
                self.heads
            )
        }
        // Every index is below `neighbours.len() / k` (checked in `new`), so below `nodes`.
        if !hidden.is_multiple_of(self.heads) || self.neighbours.len() != nodes * self.k {
            candle_core::bail!(
                "gat-attention: {nodes} nodes, hidden {hidden}, {} heads, {} neighbour entries for k = {}",
                self.heads,
                self.neighbours.len(),
                self.k
            )
        }
        Ok(Dims {
            nodes,
            hidden,
            d: hidden / self.heads,
        })
    }

    /// Attention weights of node `i` into `alpha`, head-major [heads × k]; the pre-activation
    /// scores into `e` (same layout); `sums` is scratch of `heads` values.
    #[inline(always)]
    fn weights(
        &self,
        i: usize,
        s_src: &[f32],
        s_dst: &[f32],
        e: &mut [f32],
        alpha: &mut [f32],
        sums: &mut [f32],
    ) {
        let (heads, k) = (self.heads, self.k);
        let src = &s_src[i * heads..(i + 1) * heads];
        for (j, &n) in self.neighbours[i * k..(i + 1) * k].iter().enumerate() {
            let dst = &s_dst[n as usize * heads..(n as usize + 1) * heads];
            for h in 0..heads {
                e[h * k + j] = src[h] + dst[h];
            }
        }
        let slope = self.slope;
        for (a, &x) in alpha.iter_mut().zip(e.iter()) {
            *a = if x > 0.0 { x } else { slope * x };
        }
        for (ah, sum) in alpha.chunks_exact_mut(k).zip(sums.iter_mut()) {
            let max = ah
                .iter()
                .fold(f32::NEG_INFINITY, |m, &a| if a > m { a } else { m });
            for a in ah.iter_mut() {
                *a -= max;
            }
            for a in ah.iter_mut() {
                *a = exp_nonpositive(*a);
            }
            *sum = 1.0 / ah.iter().sum::<f32>();
            for a in ah.iter_mut() {
                *a *= *sum;
            }
        }
    }

    fn forward(&self, x: &[f32], s_src: &[f32], s_dst: &[f32], dims: &Dims) -> Vec<f32> {
        use rayon::prelude::*;
        let mut out = vec![0.0f32; dims.nodes * dims.hidden];
        let work = |(c, rows): (usize, &mut [f32])| {
            with_best_isa!(self.forward_rows(c * CHUNK, rows, x, s_src, s_dst, dims))
        };
        if inline() {
            out.chunks_mut(CHUNK * dims.hidden)
                .enumerate()
                .for_each(work);
        } else {
            out.par_chunks_mut(CHUNK * dims.hidden)
                .enumerate()
                .for_each(work);
        }
        out
    }

    /// Output rows of nodes `first..` into `rows`.
    #[inline(always)]
    fn forward_rows(
        &self,
        first: usize,
        rows: &mut [f32],
        x: &[f32],
        s_src: &[f32],
        s_dst: &[f32],
        dims: &Dims,
    ) {
        let Dims { hidden, d, .. } = *dims;
        let (k, heads) = (self.k, self.heads);
        let (mut e, mut alpha, mut sums) =
            (vec![0.0; k * heads], vec![0.0; k * heads], vec![0.0; heads]);
        for (r, o) in rows.chunks_exact_mut(hidden).enumerate() {
            let i = first + r;
            self.weights(i, s_src, s_dst, &mut e, &mut alpha, &mut sums);
            let nbr = &self.neighbours[i * k..(i + 1) * k];
            for (h, (oh, ah)) in o.chunks_exact_mut(d).zip(alpha.chunks_exact(k)).enumerate() {
                // Blocks of channels accumulate in registers over the neighbours; 32 at a time
                // keeps four independent add chains in flight.
                let mut c = h * d;
                let mut wide = oh.chunks_exact_mut(32);
                for block in &mut wide {
                    block.copy_from_slice(&gather_sum::<32>(nbr, ah, x, hidden, c));
                    c += 32;
                }
                let mut blocks = wide.into_remainder().chunks_exact_mut(8);
                for block in &mut blocks {
                    block.copy_from_slice(&gather_sum::<8>(nbr, ah, x, hidden, c));
                    c += 8;
                }
                for (t, out) in blocks.into_remainder().iter_mut().enumerate() {
                    *out = nbr.iter().zip(ah).fold(0.0, |acc, (&n, &a)| {
                        acc + a * x[n as usize * hidden + c + t]
                    });
                }
            }
        }
    }

    /// Gradients with respect to `x`, `s_src` and `s_dst` given the output's gradient `g`.
    ///
    /// Per node (in parallel): the weights, ∂L/∂s_src and each edge's ∂L/∂e; then per target node
    /// (in parallel, over the reversed edges in a fixed order): ∂L/∂x and ∂L/∂s_dst. No sum runs
    /// across threads, so the result does not depend on the thread count.
    fn backward(
        &self,
        x: &[f32],
        s_src: &[f32],
        s_dst: &[f32],
        g: &[f32],
        dims: &Dims,
    ) -> [Vec<f32>; 3] {
        use rayon::prelude::*;
        let Dims { nodes, hidden, .. } = *dims;
        let (k, heads) = (self.k, self.heads);
        let edge = k * heads;
        let mut alpha = vec![0.0f32; nodes * edge];
        let mut de = vec![0.0f32; nodes * edge];
        let mut gs = vec![0.0f32; nodes * heads];
        let sources = |(c, ((alpha, de), gs)): SourceChunk<'_>| {
            with_best_isa!(self.backward_sources(
                c * CHUNK,
                alpha,
                de,
                gs,
                x,
                s_src,
                s_dst,
                g,
                dims
            ))
        };
        if inline() {
            alpha
                .chunks_mut(CHUNK * edge)
                .zip(de.chunks_mut(CHUNK * edge))
                .zip(gs.chunks_mut(CHUNK * heads))
                .enumerate()
                .for_each(sources);
        } else {
            alpha
                .par_chunks_mut(CHUNK * edge)
                .zip(de.par_chunks_mut(CHUNK * edge))
                .zip(gs.par_chunks_mut(CHUNK * heads))
                .enumerate()
                .for_each(sources);
        }
        // Reverse edges: for each target node, its incoming edges (i·k + j) in increasing order.
        let mut offsets = vec![0usize; nodes + 1];
        for &n in self.neighbours.iter() {
            offsets[n as usize + 1] += 1;
        }
        for t in 0..nodes {
            offsets[t + 1] += offsets[t];
        }
        let mut fill = offsets.clone();
        let mut incoming = vec![0u32; self.neighbours.len()];
        for (edge_index, &n) in self.neighbours.iter().enumerate() {
            incoming[fill[n as usize]] = edge_index as u32;
            fill[n as usize] += 1;
        }
        let reverse = Reverse {
            offsets: &offsets,
            incoming: &incoming,
            alpha: &alpha,
            de: &de,
        };
        let mut gx = vec![0.0f32; nodes * hidden];
        let mut gd = vec![0.0f32; nodes * heads];
        let targets = |(c, (gx, gd)): (usize, (&mut [f32], &mut [f32]))| {
            with_best_isa!(self.backward_targets(c * CHUNK, gx, gd, &reverse, g, dims))
        };
        if inline() {
            gx.chunks_mut(CHUNK * hidden)
                .zip(gd.chunks_mut(CHUNK * heads))
                .enumerate()
                .for_each(targets);
        } else {
            gx.par_chunks_mut(CHUNK * hidden)
                .zip(gd.par_chunks_mut(CHUNK * heads))
                .enumerate()
                .for_each(targets);
        }
        [gx, gs, gd]
    }

    /// Weights, ∂L/∂e per edge and ∂L/∂s_src of nodes `first..`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn backward_sources(
        &self,
        first: usize,
        alpha_rows: &mut [f32],
        de_rows: &mut [f32],
        gs_rows: &mut [f32],
        x: &[f32],
        s_src: &[f32],
        s_dst: &[f32],
        g: &[f32],
        dims: &Dims,
    ) {
        let Dims { hidden, d, .. } = *dims;
        let (k, heads) = (self.k, self.heads);
        let edge = k * heads;
        let (mut e, mut dalpha, mut sums) = (vec![0.0; edge], vec![0.0; edge], vec![0.0; heads]);
        for (r, ((alpha, de), gsi)) in alpha_rows
            .chunks_exact_mut(edge)
            .zip(de_rows.chunks_exact_mut(edge))
            .zip(gs_rows.chunks_exact_mut(heads))
            .enumerate()
        {
            let i = first + r;
            self.weights(i, s_src, s_dst, &mut e, alpha, &mut sums);
            let gi = &g[i * hidden..(i + 1) * hidden];
            for (j, &n) in self.neighbours[i * k..(i + 1) * k].iter().enumerate() {
                let xr = &x[n as usize * hidden..(n as usize + 1) * hidden];
                for (h, (xh, gh)) in xr.chunks_exact(d).zip(gi.chunks_exact(d)).enumerate() {
                    dalpha[h * k + j] = xh.iter().zip(gh).map(|(a, b)| a * b).sum();
                }
            }
            for h in 0..heads {
                let (ah, dah, eh) = (
                    &alpha[h * k..(h + 1) * k],
                    &dalpha[h * k..(h + 1) * k],
                    &e[h * k..(h + 1) * k],
                );
                let weighted: f32 = ah.iter().zip(dah).map(|(a, da)| a * da).sum();
                let mut total = 0.0;
                for (((o, a), da), ej) in de[h * k..(h + 1) * k].iter_mut().zip(ah).zip(dah).zip(eh)
                {
                    let dl = a * (da - weighted);
                    *o = if *ej > 0.0 { dl } else { self.slope * dl };
                    total += *o;
                }
                gsi[h] = total;
            }
        }
    }

    /// ∂L/∂x and ∂L/∂s_dst of target nodes `first..`, summed over their incoming edges.
    #[inline(always)]
    fn backward_targets(
        &self,
        first: usize,
        gx_rows: &mut [f32],
        gd_rows: &mut [f32],
        reverse: &Reverse<'_>,
        g: &[f32],
        dims: &Dims,
    ) {
        let Dims { hidden, d, .. } = *dims;
        let (k, heads) = (self.k, self.heads);
        for (r, (gxt, gdt)) in gx_rows
            .chunks_exact_mut(hidden)
            .zip(gd_rows.chunks_exact_mut(heads))
            .enumerate()
        {
            let t = first + r;
            for &edge_index in &reverse.incoming[reverse.offsets[t]..reverse.offsets[t + 1]] {
                let (i, j) = (edge_index as usize / k, edge_index as usize % k);
                let base = i * k * heads + j;
                let gi = &g[i * hidden..(i + 1) * hidden];
                for (h, (gxh, gh)) in gxt.chunks_exact_mut(d).zip(gi.chunks_exact(d)).enumerate() {
                    axpy(reverse.alpha[base + h * k], gh, gxh);
                    gdt[h] += reverse.de[base + h * k];
                }
            }
        }
    }
}

/// A parallel work item of the source pass: chunk index, then its α, ∂L/∂e and ∂L/∂s_src rows.
type SourceChunk<'a> = (usize, ((&'a mut [f32], &'a mut [f32]), &'a mut [f32]));

/// The reversed edge lists and the per-edge values the target pass reads.
struct Reverse<'a> {
    offsets: &'a [usize],
    incoming: &'a [u32],
    alpha: &'a [f32],
    de: &'a [f32],
}

/// AVX2 builds of the row kernels (the same arithmetic in the same order, wider registers).
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::*;

    #[target_feature(enable = "avx2")]
    pub(super) fn forward_rows(
        op: &GatAttention,
        first: usize,
        rows: &mut [f32],
        x: &[f32],
        s_src: &[f32],
        s_dst: &[f32],
        dims: &Dims,
    ) {
        op.forward_rows(first, rows, x, s_src, s_dst, dims)
    }

    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2")]
    pub(super) fn backward_sources(
        op: &GatAttention,
        first: usize,
        alpha: &mut [f32],
        de: &mut [f32],
        gs: &mut [f32],
        x: &[f32],
        s_src: &[f32],
        s_dst: &[f32],
        g: &[f32],
        dims: &Dims,
    ) {
        op.backward_sources(first, alpha, de, gs, x, s_src, s_dst, g, dims)
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn backward_targets(
        op: &GatAttention,
        first: usize,
        gx: &mut [f32],
        gd: &mut [f32],
        reverse: &Reverse<'_>,
        g: &[f32],
        dims: &Dims,
    ) {
        op.backward_targets(first, gx, gd, reverse, g, dims)
    }
}

fn slice<'a>(s: &'a CpuStorage, l: &Layout) -> Result<&'a [f32]> {
    match l.contiguous_offsets() {
        Some((start, end)) => Ok(&s.as_slice::<f32>()?[start..end]),
        None => candle_core::bail!("gat-attention: input is not contiguous"),
    }
}

impl CustomOp3 for GatAttention {
    fn name(&self) -> &'static str {
        "gat-attention"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let dims = self.dims(l1.shape(), l2.shape(), l3.shape())?;
        let out = self.forward(slice(s1, l1)?, slice(s2, l2)?, slice(s3, l3)?, &dims);
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        s_src: &Tensor,
        s_dst: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let dims = self.dims(x.shape(), s_src.shape(), s_dst.shape())?;
        let host = |t: &Tensor| t.flatten_all()?.to_vec1::<f32>();
        let [gx, gs, gd] =
            self.backward(&host(x)?, &host(s_src)?, &host(s_dst)?, &host(grad)?, &dims);
        let dev = x.device();
        Ok((
            Some(Tensor::from_vec(gx, x.shape(), dev)?),
            Some(Tensor::from_vec(gs, s_src.shape(), dev)?),
            Some(Tensor::from_vec(gd, s_dst.shape(), dev)?),
        ))
    }
}

/// Fused neighbour attention: `x` [nodes, hidden], `s_src` / `s_dst` [nodes, heads] → [nodes, hidden].
pub fn gat_attention(
    x: &Tensor,
    s_src: &Tensor,
    s_dst: &Tensor,
    op: &GatAttention,
) -> Result<Tensor> {
    x.contiguous()?.apply_op3_arc(
        &s_src.contiguous()?,
        &s_dst.contiguous()?,
        Arc::new(Box::new(op.clone())),
    )
}

/// The same attention composed of candle ops (gather, softmax, weighted sum): the reference.
pub fn gat_attention_reference(
    x: &Tensor,
    s_src: &Tensor,
    s_dst: &Tensor,
    op: &GatAttention,
) -> Result<Tensor> {
    let (nodes, hidden) = x.dims2()?;
    let (k, heads) = (op.k, op.heads);
    let idx = Tensor::from_slice(op.neighbours(), nodes * k, x.device())?;
    let xg = x
        .index_select(&idx, 0)?
        .reshape((nodes, k, heads, hidden / heads))?;
    let sd = s_dst.index_select(&idx, 0)?.reshape((nodes, k, heads))?;
    let e = sd.broadcast_add(&s_src.unsqueeze(1)?)?;
    let e = candle_nn::ops::leaky_relu(&e, f64::from(op.slope))?;
    let alpha = candle_nn::ops::softmax(&e, 1)?;
    let out = xg.broadcast_mul(&alpha.unsqueeze(3)?)?.sum(1)?;
    out.reshape((nodes, hidden))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::KnnGraph;
    use candle_core::{Device, Var};
    use rand::{Rng, SeedableRng};

    fn case(
        seed: u64,
        n: usize,
        k: usize,
        hidden: usize,
        heads: usize,
    ) -> (Var, Var, Var, GatAttention) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let points: Vec<[f32; 3]> = (0..n)
            .map(|_| [rng.random(), rng.random(), rng.random()])
            .collect();
        let g = KnnGraph::of_cloud(&points, k);
        let mut rand =
            |len: usize| -> Vec<f32> { (0..len).map(|_| rng.random_range(-1.0..1.0)).collect() };
        let dev = Device::Cpu;
        let x = Var::from_vec(rand(n * hidden), (n, hidden), &dev).unwrap();
        let s = Var::from_vec(rand(n * heads), (n, heads), &dev).unwrap();
        let d = Var::from_vec(rand(n * heads), (n, heads), &dev).unwrap();
        let op = GatAttention::new(&g.neighbours, k, heads, ATTENTION_SLOPE).unwrap();
        (x, s, d, op)
    }

    fn max_diff(a: &Tensor, b: &Tensor) -> f32 {
        (a - b)
            .unwrap()
            .abs()
            .unwrap()
            .flatten_all()
            .unwrap()
            .max(0)
            .unwrap()
            .to_scalar::<f32>()
            .unwrap()
    }

    #[test]
    fn fused_attention_matches_the_op_by_op_version_forward_and_backward() {
        // Head widths 4, 32 and 43 cover the scalar, 8-wide and 32-wide kernel paths.
        for (hidden, heads) in [(12, 3), (64, 2), (86, 2)] {
            let (x, s, d, op) = case(3, 150, 7, hidden, heads);
            let w = Tensor::randn(0f32, 1.0, (150, hidden), &Device::Cpu).unwrap();
            let fused = gat_attention(&x, &s, &d, &op).unwrap();
            let reference = gat_attention_reference(&x, &s, &d, &op).unwrap();
            assert!(max_diff(&fused, &reference) < 1e-5, "hidden {hidden}");
            let gf = (fused * &w).unwrap().sum_all().unwrap().backward().unwrap();
            let gr = (reference * &w)
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap();
            for v in [&x, &s, &d] {
                let (a, b) = (gf.get(v).unwrap(), gr.get(v).unwrap());
                assert!(
                    max_diff(a, b) < 1e-4,
                    "hidden {hidden}: gradient differs by {}",
                    max_diff(a, b)
                );
            }
        }
    }

    #[test]
    fn fused_attention_gradient_matches_finite_differences() {
        let eps = 2e-3f32;
        // The check is only sound away from the LeakyReLU kink: take the first seed whose scores
        // all lie more than 5 ε from it.
        let closest = |s: &Var, d: &Var, op: &GatAttention| {
            let (sv, dv) = (s.to_vec2::<f32>().unwrap(), d.to_vec2::<f32>().unwrap());
            (0..12 * 4)
                .flat_map(|e| (0..2).map(move |h| (e, h)))
                .map(|(e, h)| (sv[e / 4][h] + dv[op.neighbours[e] as usize][h]).abs())
                .fold(f32::INFINITY, f32::min)
        };
        let (x, s, d, op) = (5..200)
            .map(|seed| case(seed, 12, 4, 6, 2))
            .find(|(_, s, d, op)| closest(s, d, op) > 5.0 * eps)
            .unwrap();
        let w = Tensor::randn(0f32, 1.0, (12, 6), &Device::Cpu).unwrap();
        let loss = |x: &Tensor, s: &Tensor, d: &Tensor| -> f64 {
            let out = gat_attention(x, s, d, &op).unwrap();
            let out = out.to_dtype(candle_core::DType::F64).unwrap();
            let w = w.to_dtype(candle_core::DType::F64).unwrap();
            (out * w)
                .unwrap()
                .sum_all()
                .unwrap()
                .to_scalar::<f64>()
                .unwrap()
        };
        let grads = (gat_attention(&x, &s, &d, &op).unwrap() * &w)
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        for which in 0..3 {
            let var = [&x, &s, &d][which];
            let base = var.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let analytic = grads
                .get(var)
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            for idx in (0..base.len()).step_by(3) {
                let eval = |delta: f32| {
                    let mut v = base.clone();
                    v[idx] += delta;
                    let t = Tensor::from_vec(v, var.shape(), &Device::Cpu).unwrap();
                    let mut args = [
                        x.as_tensor().clone(),
                        s.as_tensor().clone(),
                        d.as_tensor().clone(),
                    ];
                    args[which] = t;
                    loss(&args[0], &args[1], &args[2])
                };
                let numeric = (eval(eps) - eval(-eps)) / (2.0 * f64::from(eps));
                let a = f64::from(analytic[idx]);
                assert!(
                    (numeric - a).abs() < 2e-3 * (1.0 + a.abs()),
                    "input {which}[{idx}]: {a} vs {numeric}"
                );
            }
        }
    }

    #[test]
    fn the_fast_exponential_matches_the_library_one() {
        for i in 0..=20_000 {
            let x = -(i as f32) * 0.005;
            let (fast, exact) = (exp_nonpositive(x), x.exp());
            assert!(
                (fast - exact).abs() <= (1e-6 + 1e-7 * x.abs()) * exact + 1e-30,
                "exp({x}) = {fast}, not {exact}"
            );
        }
        assert!(exp_nonpositive(-200.0) >= 0.0 && exp_nonpositive(-200.0) < 1e-37);
    }

    #[test]
    fn fused_attention_refuses_mismatched_shapes() {
        let (x, s, _d, op) = case(1, 10, 3, 4, 2);
        let short = Tensor::zeros((9, 2), candle_core::DType::F32, &Device::Cpu).unwrap();
        assert!(gat_attention(&x, &s, &short, &op).is_err());
    }
}
