//! The histogram GBDT against forust-ml as an oracle, both with squared loss and the same
//! depth, learning rate, bins, L2 and tree count, on a noisy nonlinear function: the two
//! models' test predictions agree closely and reach the same accuracy.

use engine::affect::{Gbdt, GbdtParams, Loss, Matrix};
use forust_ml::GradientBooster;
use forust_ml::objective::ObjectiveType;

fn data(n: usize, seed: u64) -> (Vec<f32>, Vec<f64>, Vec<f64>) {
    let mut s = seed;
    let mut unit = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut x, mut y, mut truth) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..n {
        let row: Vec<f64> = (0..6).map(|_| unit() * 4.0 - 2.0).collect();
        let f = row[0].sin() * 2.0 + row[1] * row[1] - 0.5 * row[2] + (row[3] > 0.5) as i32 as f64;
        x.extend(row.iter().map(|v| *v as f32));
        truth.push(f);
        y.push(f + (unit() - 0.5) * 0.5);
    }
    (x, y, truth)
}

#[test]
fn agrees_with_forust_ml_on_squared_loss() {
    let (n, cols) = (4000, 6);
    let (x, y, _) = data(n, 1);
    let (tx, _, truth) = data(1000, 2);
    let params = GbdtParams {
        loss: Loss::Squared,
        learning_rate: 0.1,
        max_depth: 4,
        max_trees: 300,
        min_child_weight: 1.0,
        lambda: 1.0,
        max_bins: 64,
        early_stopping_rounds: 10_000,
        subsample: 1.0,
        colsample: 1.0,
        seed: 3,
    };
    let ours = Gbdt::fit(&Matrix::new(n, cols, x.clone()).unwrap(), &y, None, &params);
    let ours_pred = ours.predict_all(&Matrix::new(1000, cols, tx.clone()).unwrap());

    let column_major = |rows: usize, v: &[f32]| -> Vec<f64> {
        (0..cols)
            .flat_map(|c| (0..rows).map(move |r| v[r * cols + c] as f64))
            .collect()
    };
    let train = column_major(n, &x);
    let test = column_major(1000, &tx);
    let mut oracle = GradientBooster::default()
        .set_objective_type(ObjectiveType::SquaredLoss)
        .set_iterations(300)
        .set_learning_rate(0.1)
        .set_max_depth(4)
        .set_nbins(64)
        .set_l2(1.0)
        .set_min_leaf_weight(1.0)
        .set_parallel(false);
    oracle
        .fit_unweighted(&forust_ml::Matrix::new(&train, n, cols), &y, None)
        .unwrap();
    let oracle_pred = oracle.predict(&forust_ml::Matrix::new(&test, 1000, cols), false);

    let mae = |p: &[f64]| {
        p.iter()
            .zip(&truth)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>()
            / truth.len() as f64
    };
    let between = ours_pred
        .iter()
        .zip(&oracle_pred)
        .map(|(a, b)| (a - b).abs())
        .sum::<f64>()
        / truth.len() as f64;
    let (ours_mae, oracle_mae) = (mae(&ours_pred), mae(&oracle_pred));
    eprintln!(
        "MAE to the noiseless truth: ours {ours_mae:.4}, forust-ml {oracle_mae:.4}; mean |ours - forust| {between:.4}"
    );
    assert!(
        ours_mae <= oracle_mae * 1.15 + 0.01,
        "ours {ours_mae} vs forust-ml {oracle_mae}"
    );
    assert!(between < 0.15, "predictions differ by {between} on average");
}
