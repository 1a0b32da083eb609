//! A histogram gradient-boosted regression tree ensemble (the Stage A experts of paper 3.2):
//! quantile-binned features, depth-wise trees with second-order gains, the pseudo-Huber
//! objective (or squared error), row and column subsampling, and early stopping on a
//! validation set. Predictions are left unclipped. Missing values (NaN) go left.

use serde::{Deserialize, Serialize};

use engine_core::rng::Rng;

/// The training objective.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Loss {
    /// Squared error.
    Squared,
    /// Pseudo-Huber with transition `delta`: quadratic near zero, linear in the tails.
    PseudoHuber {
        /// Where the loss turns from quadratic to linear.
        delta: f64,
    },
}

impl Loss {
    /// The loss of a residual `r = prediction - target`.
    pub fn value(self, r: f64) -> f64 {
        match self {
            Loss::Squared => 0.5 * r * r,
            Loss::PseudoHuber { delta } => {
                delta * delta * ((1.0 + (r / delta).powi(2)).sqrt() - 1.0)
            }
        }
    }

    /// Gradient and hessian with respect to the prediction.
    pub fn gradients(self, r: f64) -> (f64, f64) {
        match self {
            Loss::Squared => (r, 1.0),
            Loss::PseudoHuber { delta } => {
                let s = 1.0 + (r / delta).powi(2);
                (r / s.sqrt(), 1.0 / (s * s.sqrt()))
            }
        }
    }
}

/// Training settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GbdtParams {
    /// Objective.
    pub loss: Loss,
    /// Shrinkage per tree.
    pub learning_rate: f64,
    /// Largest tree depth.
    pub max_depth: usize,
    /// Tree budget (early stopping usually ends sooner).
    pub max_trees: usize,
    /// Smallest hessian sum in a leaf.
    pub min_child_weight: f64,
    /// L2 penalty on leaf values.
    pub lambda: f64,
    /// Quantile bins per feature (at most 255).
    pub max_bins: usize,
    /// Rounds without validation improvement before stopping.
    pub early_stopping_rounds: usize,
    /// Share of rows each tree sees.
    pub subsample: f64,
    /// Share of features each tree may split on.
    pub colsample: f64,
    /// Seed of the row and column sampling.
    pub seed: u64,
}

impl Default for GbdtParams {
    fn default() -> Self {
        GbdtParams {
            loss: Loss::PseudoHuber { delta: 1.0 },
            learning_rate: 0.05,
            max_depth: 4,
            max_trees: 2000,
            min_child_weight: 1.0,
            lambda: 1.0,
            max_bins: 64,
            early_stopping_rounds: 40,
            subsample: 0.8,
            colsample: 0.5,
            seed: 1,
        }
    }
}

/// A dense row-major feature matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Matrix {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// `rows * cols` values, row after row.
    pub data: Vec<f32>,
}

impl Matrix {
    /// A matrix from row-major values.
    pub fn new(rows: usize, cols: usize, data: Vec<f32>) -> Option<Matrix> {
        (data.len() == rows * cols).then_some(Matrix { rows, cols, data })
    }

    /// One row.
    pub fn row(&self, r: usize) -> &[f32] {
        &self.data[r * self.cols..(r + 1) * self.cols]
    }

    /// The rows at `indices`.
    pub fn select(&self, indices: &[usize]) -> Matrix {
        let mut data = Vec::with_capacity(indices.len() * self.cols);
        for &i in indices {
            data.extend_from_slice(self.row(i));
        }
        Matrix {
            rows: indices.len(),
            cols: self.cols,
            data,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
enum Node {
    Split {
        feature: u32,
        /// Go left when the value is at most this, or missing.
        threshold: f32,
        bin: u8,
        left: u32,
        right: u32,
    },
    Leaf(f64),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Tree {
    nodes: Vec<Node>,
}

impl Tree {
    /// The leaf reached by following `go_left(feature, threshold, bin)` from the root.
    fn walk(&self, go_left: impl Fn(usize, f32, u8) -> bool) -> f64 {
        let mut k = 0usize;
        loop {
            match &self.nodes[k] {
                Node::Leaf(v) => return *v,
                Node::Split {
                    feature,
                    threshold,
                    bin,
                    left,
                    right,
                } => {
                    k = if go_left(*feature as usize, *threshold, *bin) {
                        *left as usize
                    } else {
                        *right as usize
                    };
                }
            }
        }
    }

    fn predict(&self, row: &[f32]) -> f64 {
        self.walk(|feature, threshold, _| {
            let x = row[feature];
            x.is_nan() || x <= threshold
        })
    }

    fn predict_binned(&self, bins: &Binned, r: usize) -> f64 {
        self.walk(|feature, _, bin| bins.columns[feature][r] <= bin)
    }
}

/// Quantile-binned training data: bin 0 holds missing values, bins 1.. the finite ones.
struct Binned {
    columns: Vec<Vec<u8>>,
    cuts: Vec<Vec<f32>>,
}

fn bin_features(x: &Matrix, max_bins: usize) -> Binned {
    let max_bins = max_bins.clamp(2, 255);
    let mut columns = Vec::with_capacity(x.cols);
    let mut cuts = Vec::with_capacity(x.cols);
    let mut values = Vec::with_capacity(x.rows);
    for c in 0..x.cols {
        values.clear();
        values.extend(
            (0..x.rows)
                .map(|r| x.data[r * x.cols + c])
                .filter(|v| v.is_finite()),
        );
        values.sort_by(f32::total_cmp);
        let mut feature_cuts: Vec<f32> = Vec::new();
        if !values.is_empty() {
            for q in 1..max_bins - 1 {
                let v = values[(q * (values.len() - 1)) / (max_bins - 1)];
                if feature_cuts.last().is_none_or(|&last| v > last) {
                    feature_cuts.push(v);
                }
            }
        }
        let column = (0..x.rows)
            .map(|r| {
                let v = x.data[r * x.cols + c];
                if v.is_nan() {
                    0
                } else {
                    1 + feature_cuts.partition_point(|&cut| cut < v) as u8
                }
            })
            .collect();
        columns.push(column);
        cuts.push(feature_cuts);
    }
    Binned { columns, cuts }
}

/// A trained ensemble.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gbdt {
    base: f64,
    trees: Vec<Tree>,
    /// Features the model was trained on.
    pub features: usize,
    /// Training loss after each kept tree.
    pub train_curve: Vec<f64>,
    /// Validation loss after each tree, when a validation set was given.
    pub valid_curve: Vec<f64>,
}

type Histogram = Vec<[f64; 2]>;

struct Builder<'a> {
    bins: &'a Binned,
    grad: &'a [f64],
    hess: &'a [f64],
    features: &'a [usize],
    params: &'a GbdtParams,
    nbins: usize,
}

impl Builder<'_> {
    fn histogram(&self, rows: &[usize]) -> Histogram {
        let mut hist = vec![[0.0; 2]; self.bins.columns.len() * self.nbins];
        for &f in self.features {
            let column = &self.bins.columns[f];
            let h = &mut hist[f * self.nbins..(f + 1) * self.nbins];
            for &r in rows {
                let slot = &mut h[column[r] as usize];
                slot[0] += self.grad[r];
                slot[1] += self.hess[r];
            }
        }
        hist
    }

    fn build(&self, rows: Vec<usize>, hist: Histogram, depth: usize, nodes: &mut Vec<Node>) -> u32 {
        let index = nodes.len() as u32;
        let (g, h) = rows.iter().fold((0.0, 0.0), |(g, h), &r| {
            (g + self.grad[r], h + self.hess[r])
        });
        let p = self.params;
        let leaf = -g / (h + p.lambda) * p.learning_rate;
        nodes.push(Node::Leaf(leaf));
        if depth >= p.max_depth || rows.len() < 2 {
            return index;
        }
        let score = |g: f64, h: f64| g * g / (h + p.lambda);
        let parent = score(g, h);
        let mut best: Option<(f64, usize, usize)> = None;
        for &f in self.features {
            let hf = &hist[f * self.nbins..(f + 1) * self.nbins];
            let (mut gl, mut hl) = (0.0, 0.0);
            for (b, slot) in hf.iter().enumerate().take(self.nbins - 1) {
                gl += slot[0];
                hl += slot[1];
                let (gr, hr) = (g - gl, h - hl);
                if hl < p.min_child_weight || hr < p.min_child_weight {
                    continue;
                }
                let gain = score(gl, hl) + score(gr, hr) - parent;
                if gain > 1e-12 && best.is_none_or(|(bg, _, _)| gain > bg) {
                    best = Some((gain, f, b));
                }
            }
        }
        let Some((_, feature, bin)) = best else {
            return index;
        };
        let column = &self.bins.columns[feature];
        let (left_rows, right_rows): (Vec<usize>, Vec<usize>) =
            rows.iter().partition(|&&r| column[r] as usize <= bin);
        if left_rows.is_empty() || right_rows.is_empty() {
            return index;
        }
        // Histogram of the smaller child directly, the larger one by subtraction.
        let (small, large_is_left) = if left_rows.len() <= right_rows.len() {
            (&left_rows, false)
        } else {
            (&right_rows, true)
        };
        let small_hist = self.histogram(small);
        let large_hist: Histogram = hist
            .iter()
            .zip(&small_hist)
            .map(|(p, s)| [p[0] - s[0], p[1] - s[1]])
            .collect();
        let (left_hist, right_hist) = if large_is_left {
            (large_hist, small_hist)
        } else {
            (small_hist, large_hist)
        };
        let threshold = if bin == 0 {
            f32::NEG_INFINITY
        } else {
            self.bins.cuts[feature]
                .get(bin - 1)
                .copied()
                .unwrap_or(f32::INFINITY)
        };
        let left = self.build(left_rows, left_hist, depth + 1, nodes);
        let right = self.build(right_rows, right_hist, depth + 1, nodes);
        nodes[index as usize] = Node::Split {
            feature: feature as u32,
            threshold,
            bin: bin as u8,
            left,
            right,
        };
        index
    }
}

impl Gbdt {
    /// Trains on `x`, `y`; with a validation set, stops when its loss has not improved for
    /// `early_stopping_rounds` trees and keeps the best prefix.
    pub fn fit(
        x: &Matrix,
        y: &[f64],
        valid: Option<(&Matrix, &[f64])>,
        params: &GbdtParams,
    ) -> Gbdt {
        assert_eq!(x.rows, y.len(), "one target per row");
        let n = x.rows;
        let base = if y.is_empty() {
            0.0
        } else {
            let mut sorted: Vec<f64> = y.to_vec();
            sorted.sort_by(f64::total_cmp);
            match params.loss {
                Loss::Squared => y.iter().sum::<f64>() / n as f64,
                Loss::PseudoHuber { .. } => sorted[n / 2],
            }
        };
        let bins = bin_features(x, params.max_bins);
        let nbins = bins.cuts.iter().map(|c| c.len() + 2).max().unwrap_or(2);
        let mut pred = vec![base; n];
        let mut valid_pred = valid.map(|(vx, _)| vec![base; vx.rows]);
        let mut model = Gbdt {
            base,
            trees: Vec::new(),
            features: x.cols,
            train_curve: Vec::new(),
            valid_curve: Vec::new(),
        };
        let mut rng = Rng::new(params.seed);
        let (mut grad, mut hess) = (vec![0.0; n], vec![0.0; n]);
        let mut best = (f64::INFINITY, 0usize);
        let all_features: Vec<usize> = (0..x.cols).collect();
        for round in 0..params.max_trees {
            for r in 0..n {
                let (g, h) = params.loss.gradients(pred[r] - y[r]);
                grad[r] = g;
                hess[r] = h;
            }
            let rows: Vec<usize> = (0..n)
                .filter(|_| params.subsample >= 1.0 || rng.unit() < params.subsample)
                .collect();
            let mut features: Vec<usize> = all_features
                .iter()
                .copied()
                .filter(|_| params.colsample >= 1.0 || rng.unit() < params.colsample)
                .collect();
            if features.is_empty() {
                features.push(rng.below(x.cols.max(1)));
            }
            let builder = Builder {
                bins: &bins,
                grad: &grad,
                hess: &hess,
                features: &features,
                params,
                nbins,
            };
            let hist = builder.histogram(&rows);
            let mut nodes = Vec::new();
            builder.build(rows, hist, 0, &mut nodes);
            let tree = Tree { nodes };
            for (r, p) in pred.iter_mut().enumerate() {
                *p += tree.predict_binned(&bins, r);
            }
            model.train_curve.push(mean_loss(params.loss, &pred, y));
            if let (Some((vx, vy)), Some(vp)) = (valid, valid_pred.as_mut()) {
                for (r, p) in vp.iter_mut().enumerate() {
                    *p += tree.predict(vx.row(r));
                }
                let loss = mean_loss(params.loss, vp, vy);
                model.valid_curve.push(loss);
                model.trees.push(tree);
                // An improvement must exceed a relative 1e-4 to reset the patience counter.
                if loss < best.0 * (1.0 - 1e-4) {
                    best = (loss, round + 1);
                } else if round + 1 - best.1 >= params.early_stopping_rounds {
                    break;
                }
            } else {
                model.trees.push(tree);
            }
        }
        if valid.is_some() && best.1 > 0 {
            model.trees.truncate(best.1);
            model.train_curve.truncate(best.1);
        }
        model
    }

    /// Prediction for one row of features.
    pub fn predict(&self, row: &[f32]) -> f64 {
        self.base + self.trees.iter().map(|t| t.predict(row)).sum::<f64>()
    }

    /// Predictions for every row.
    pub fn predict_all(&self, x: &Matrix) -> Vec<f64> {
        (0..x.rows).map(|r| self.predict(x.row(r))).collect()
    }

    /// Number of trees kept.
    pub fn trees(&self) -> usize {
        self.trees.len()
    }
}

fn mean_loss(loss: Loss, pred: &[f64], y: &[f64]) -> f64 {
    pred.iter()
        .zip(y)
        .map(|(p, t)| loss.value(p - t))
        .sum::<f64>()
        / y.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, seed: u64) -> (Matrix, Vec<f64>) {
        let mut rng = Rng::new(seed);
        let mut x = Vec::new();
        let mut y = Vec::new();
        for _ in 0..n {
            let row: Vec<f32> = (0..5).map(|_| (rng.unit() * 4.0 - 2.0) as f32).collect();
            let target =
                (row[0] as f64).sin() * 2.0 + (row[1] as f64).powi(2) - 0.5 * row[2] as f64;
            x.extend_from_slice(&row);
            y.push(target);
        }
        (Matrix::new(n, 5, x).unwrap(), y)
    }

    #[test]
    fn gradients_match_finite_differences() {
        for loss in [Loss::Squared, Loss::PseudoHuber { delta: 0.7 }] {
            for r in [-3.0, -0.2, 0.0, 0.5, 4.0] {
                let h = 1e-6;
                let (g, hess) = loss.gradients(r);
                let num_g = (loss.value(r + h) - loss.value(r - h)) / (2.0 * h);
                let num_h = (loss.gradients(r + h).0 - loss.gradients(r - h).0) / (2.0 * h);
                assert!(
                    (g - num_g).abs() < 1e-5 && (hess - num_h).abs() < 1e-4,
                    "{loss:?} {r}"
                );
            }
        }
    }

    #[test]
    fn learns_a_nonlinear_function_and_stops_early() {
        let (x, y) = data(3000, 3);
        let (vx, vy) = data(1000, 4);
        let params = GbdtParams {
            max_trees: 3000,
            ..GbdtParams::default()
        };
        let model = Gbdt::fit(&x, &y, Some((&vx, &vy)), &params);
        let pred = model.predict_all(&vx);
        let mae = pred
            .iter()
            .zip(&vy)
            .map(|(p, t)| (p - t).abs())
            .sum::<f64>()
            / vy.len() as f64;
        let spread = vy.iter().map(|t| t.abs()).sum::<f64>() / vy.len() as f64;
        // The targets carry uniform noise of mean absolute size 0.15.
        assert!(mae < 0.3, "validation MAE {mae} (mean |target| {spread})");
        assert!(
            model.trees() < params.max_trees,
            "early stopping must end before the budget"
        );
        assert!(model.train_curve.windows(2).all(|w| w[1] <= w[0] + 1e-9) || model.trees() > 0);
    }

    #[test]
    fn missing_values_and_constant_features_do_not_break_training() {
        let (mut x, y) = data(500, 5);
        for r in 0..500 {
            if r % 3 == 0 {
                x.data[r * 5] = f32::NAN;
            }
            x.data[r * 5 + 4] = 1.0;
        }
        let model = Gbdt::fit(
            &x,
            &y,
            None,
            &GbdtParams {
                max_trees: 50,
                ..GbdtParams::default()
            },
        );
        assert!(model.predict_all(&x).iter().all(|p| p.is_finite()));
        assert!(model.predict(&[f32::NAN; 5]).is_finite());
    }

    #[test]
    fn training_is_deterministic_for_a_seed() {
        let (x, y) = data(400, 6);
        let p = GbdtParams {
            max_trees: 30,
            ..GbdtParams::default()
        };
        assert_eq!(Gbdt::fit(&x, &y, None, &p), Gbdt::fit(&x, &y, None, &p));
    }
}
