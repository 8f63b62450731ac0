//! The kNN graph over a cloud that the message-passing layers run on.

use crate::sample::dist2;

/// Neighbour lists of a batch of clouds: `k` node indices per node, flattened, global over the batch.
#[derive(Debug, Clone, PartialEq)]
pub struct KnnGraph {
    /// Neighbours per node (the node itself included, first).
    pub k: usize,
    /// `nodes × k` indices into the batch's nodes.
    pub neighbours: Vec<u32>,
}

impl KnnGraph {
    /// The graph of one cloud: each point's `k` nearest points (itself first; ties to the lower index).
    pub fn of_cloud(points: &[[f32; 3]], k: usize) -> Self {
        let n = points.len();
        let k = k.min(n);
        let mut neighbours = Vec::with_capacity(n * k);
        let mut order: Vec<(f32, u32)> = Vec::with_capacity(n);
        for (i, p) in points.iter().enumerate() {
            order.clear();
            order.extend(points.iter().enumerate().map(|(j, q)| {
                // The point itself sorts first even among duplicates.
                let d = if i == j { -1.0 } else { dist2(p, q) };
                (d, j as u32)
            }));
            order.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let nearest = &mut order[..k];
            nearest.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            neighbours.extend(nearest.iter().map(|&(_, j)| j));
        }
        Self { k, neighbours }
    }

    /// The graph of a batch: the clouds' graphs side by side, indices offset by each cloud's first node.
    pub fn batch(graphs: &[&KnnGraph], points_per_cloud: usize) -> Self {
        let k = graphs.first().map_or(0, |g| g.k);
        let mut neighbours = Vec::with_capacity(graphs.len() * points_per_cloud * k);
        for (b, g) in graphs.iter().enumerate() {
            let offset = (b * points_per_cloud) as u32;
            neighbours.extend(g.neighbours.iter().map(|&j| j + offset));
        }
        Self { k, neighbours }
    }

    /// The same graph repeated `times` times (the K latent draws of one cloud).
    pub fn repeated(&self, times: usize, points_per_cloud: usize) -> Self {
        let graphs = vec![self; times];
        Self::batch(&graphs, points_per_cloud)
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.neighbours.len().checked_div(self.k).unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knn_lists_the_point_itself_then_its_nearest() {
        let points: Vec<[f32; 3]> = (0..6).map(|i| [i as f32, 0.0, 0.0]).collect();
        let g = KnnGraph::of_cloud(&points, 3);
        assert_eq!(g.nodes(), 6);
        assert_eq!(&g.neighbours[0..3], &[0, 1, 2]);
        assert_eq!(&g.neighbours[9..12], &[3, 2, 4]);
        let b = KnnGraph::batch(&[&g, &g], 6);
        assert_eq!(&b.neighbours[18..21], &[6, 7, 8]);
        assert_eq!(g.repeated(2, 6), b);
    }
}
