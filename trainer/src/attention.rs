//! Where a heatmap network read its answer from: the softmax over its S/8 grid of cells and
//! the soft-argmax (x̂, ŷ) its head maps to ω (`--model heatmap`, `heatmap-context`; DESIGN §2,
//! eq. 9: ω is, to first order, λ·x_v, a place in the image).
//!
//! Why: a user with their own photographs has no ground truth to score ω against, but can see
//! whether the network looked at the corridor's end or at a bright window or a poster. The
//! networks were trained on ω alone, yet models/synth's peak lies near the vanishing point:
//! on held-out 640×480 renders a median 0.10 of the width from it, the image centre 0.25
//! (models/synth/README.md). `corridor predict --overlay` draws it (corridor-eval's
//! `report::attention`), `--json` reports it.

/// One image's attention: `weights` (row-major, `grid_h × grid_w`, summing to 1) and `peak`,
/// their weighted mean of the cell centres, in [−1, 1]² of the (squashed) network input: −1 is
/// the image's left or top edge, +1 its right or bottom edge.
#[derive(Debug, Clone, PartialEq)]
pub struct Attention {
    pub grid_w: usize,
    pub grid_h: usize,
    pub weights: Vec<f32>,
    pub peak: [f64; 2],
}

impl Attention {
    /// The mean of `self` and the mirror image of `other`, the attention on the mirrored input:
    /// what ω's mirror average ((ω(x) − ω(mirror x)) / 2) read from. Symmetric by construction:
    /// a mirrored photo gets exactly the mirrored attention.
    pub fn mean_with_mirror_of(&self, other: &Attention) -> Attention {
        let w = self.grid_w;
        let weights = self
            .weights
            .iter()
            .enumerate()
            .map(|(j, a)| {
                let (r, q) = (j / w, j % w);
                (a + other.weights[r * w + (w - 1 - q)]) / 2.0
            })
            .collect();
        let peak = [(self.peak[0] - other.peak[0]) / 2.0, (self.peak[1] + other.peak[1]) / 2.0];
        Attention { weights, peak, ..*self }
    }

    /// An attention from a grid's raw, non-negative weights (row-major, `grid_h × grid_w`, not
    /// all zero; the engine passes the exponentials of the cell logits): normalized to sum 1,
    /// the peak their weighted mean of the cell centres — the soft-argmax the heatmap head
    /// reads ω from, summed in f64 in cell order.
    pub fn from_weights(grid_w: usize, grid_h: usize, raw: &[f64]) -> Attention {
        let z: f64 = raw.iter().sum();
        let mut peak = [0.0f64; 2];
        for (p, c) in raw.iter().zip(crate::model::cell_centres(grid_h, grid_w).chunks_exact(2)) {
            peak[0] += p / z * f64::from(c[0]);
            peak[1] += p / z * f64::from(c[1]);
        }
        let weights = raw.iter().map(|p| (p / z) as f32).collect();
        Attention { grid_w, grid_h, weights, peak }
    }

    /// How far the heat lies from its centroid: √(Σ p·|c − peak|²) over the cell centres c, in
    /// the grid's [−1, 1] units (1 = half the frame). Why: a network that cannot place the
    /// vanishing point spreads its heat. On 800 held-out 640×480 renders models/synth's spread
    /// told the 160 whose VP is out of view from the rest with AUC 0.86, and the reliable
    /// quarter with the widest spread had 2.5× the mean |ω error| of the narrower half
    /// (models/synth/README.md): a reason to distrust an answer, on photos with no labels.
    pub fn spread(&self) -> f64 {
        let centres = crate::model::cell_centres(self.grid_h, self.grid_w);
        let mut sum = 0.0;
        for (p, c) in self.weights.iter().zip(centres.chunks_exact(2)) {
            let (dx, dy) = (f64::from(c[0]) - self.peak[0], f64::from(c[1]) - self.peak[1]);
            sum += f64::from(*p) * (dx * dx + dy * dy);
        }
        sum.sqrt()
    }

    /// [`Self::peak`] in the pixels of a `width × height` image (u right, v down; the network's
    /// input is the whole image squashed to a square, so each axis scales on its own).
    pub fn peak_px(&self, width: u32, height: u32) -> [f64; 2] {
        [(self.peak[0] + 1.0) / 2.0 * f64::from(width), (self.peak[1] + 1.0) / 2.0 * f64::from(height)]
    }

    /// The weight at a point of the grid, in cells (cell centres at (q + ½, r + ½)): bilinear
    /// between cell centres, constant beyond the outer ones (to draw it at an image's size).
    pub fn weight_at(&self, gx: f64, gy: f64) -> f32 {
        let (w, h) = (self.grid_w, self.grid_h);
        let fx = (gx - 0.5).clamp(0.0, (w - 1) as f64);
        let fy = (gy - 0.5).clamp(0.0, (h - 1) as f64);
        let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (tx, ty) = ((fx - x0 as f64) as f32, (fy - y0 as f64) as f32);
        let g = |x: usize, y: usize| self.weights[y * w + x];
        let top = g(x0, y0) * (1.0 - tx) + g(x1, y0) * tx;
        let bottom = g(x0, y1) * (1.0 - tx) + g(x1, y1) * tx;
        top * (1.0 - ty) + bottom * ty
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(w: usize, h: usize, f: impl Fn(usize, usize) -> f32) -> Attention {
        let raw: Vec<f64> = (0..w * h).map(|j| f64::from(f(j % w, j / w))).collect();
        Attention::from_weights(w, h, &raw)
    }

    /// All the weight on one cell of a 4 × 2 grid (column 3, row 0): the peak is that cell's
    /// centre, 7/8 of the way across and 1/4 of the way down, in any image's pixels.
    #[test]
    fn the_peak_of_one_hot_cell_is_its_centre_in_pixels() {
        let a = grid(4, 2, |q, r| if (q, r) == (3, 0) { 1.0 } else { 0.0 });
        assert_eq!(a.peak_px(640, 480), [560.0, 120.0]);
        assert_eq!(a.peak_px(8, 4), [7.0, 1.0]);
    }

    /// The mirror mean of an attention with itself is its left–right symmetric part: column q
    /// and column w − 1 − q get their mean, the peak's x̂ goes to 0 and ŷ stays.
    #[test]
    fn the_mean_with_a_mirror_is_symmetric() {
        let a = grid(3, 2, |q, r| (1 + q + 3 * r) as f32);
        let m = a.mean_with_mirror_of(&a);
        // Row 0 raw 1, 2, 3 and row 1 raw 4, 5, 6 over 21: row 0 → 2, 2, 2; row 1 → 5, 5, 5.
        for (got, want) in m.weights.iter().zip([2.0, 2.0, 2.0, 5.0, 5.0, 5.0]) {
            assert!((got - want / 21.0).abs() < 1e-7, "{:?}", m.weights);
        }
        assert_eq!(m.peak[0], 0.0);
        assert_eq!(m.peak[1], a.peak[1]);
    }

    /// Half the weight on each cell of a 2 × 1 grid (centres x̂ = ∓½): the centroid is the
    /// middle and each cell ½ from it, so the spread is ½; all of it on one cell, 0.
    #[test]
    fn the_spread_is_the_heats_rms_distance_from_its_centroid() {
        let even = grid(2, 1, |_, _| 1.0);
        assert_eq!(even.peak, [0.0, 0.0]);
        assert!((even.spread() - 0.5).abs() < 1e-12, "{}", even.spread());
        assert_eq!(grid(2, 1, |q, _| q as f32).spread(), 0.0);
    }

    /// On a 2 × 2 grid of weights 1, 2 / 3, 4 (over 10): a cell centre gives its weight, the
    /// grid's centre the mean of the four, a point past the last centre the edge's value.
    #[test]
    fn weights_between_cells_are_bilinear() {
        let a = grid(2, 2, |q, r| (1 + q + 2 * r) as f32);
        let near = |got: f32, want: f32| assert!((got - want / 10.0).abs() < 1e-7, "{got} vs {want}/10");
        near(a.weight_at(0.5, 0.5), 1.0);
        near(a.weight_at(1.5, 1.5), 4.0);
        near(a.weight_at(1.0, 1.0), 2.5);
        near(a.weight_at(1.0, 0.5), 1.5);
        near(a.weight_at(9.0, 0.0), 2.0);
    }
}
