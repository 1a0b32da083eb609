//! How distinct the acts are: pairwise distances between acts on normalised statistics, the
//! ratio of between-act to within-act distance, and the silhouette score of the clips.

/// Euclidean distance between two feature vectors.
pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Pairwise distances between rows (`rows x rows`).
pub fn distance_matrix(rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
    rows.iter()
        .map(|a| rows.iter().map(|b| distance(a, b)).collect())
        .collect()
}

/// Divides every column by its largest absolute value (the paper's Table 1 normalisation:
/// each statistic relative to the act where it is largest).
pub fn normalise_columns(rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let cols = rows.first().map_or(0, |r| r.len());
    let max: Vec<f64> = (0..cols)
        .map(|k| {
            rows.iter()
                .map(|r| r[k].abs())
                .fold(0.0, f64::max)
                .max(1e-12)
        })
        .collect();
    rows.iter()
        .map(|r| r.iter().zip(&max).map(|(v, m)| v / m).collect())
        .collect()
}

/// Mean distance between clips of different acts over the mean distance between clips of the
/// same act. Above 1, acts sit apart; near 1, they mix. `None` without both kinds of pairs.
pub fn between_within_ratio(features: &[Vec<f64>], labels: &[usize]) -> Option<f64> {
    let (mut between, mut nb, mut within, mut nw) = (0.0, 0usize, 0.0, 0usize);
    for i in 0..features.len() {
        for j in i + 1..features.len() {
            let d = distance(&features[i], &features[j]);
            if labels[i] == labels[j] {
                within += d;
                nw += 1;
            } else {
                between += d;
                nb += 1;
            }
        }
    }
    (nb > 0 && nw > 0 && within > 0.0).then(|| (between / nb as f64) / (within / nw as f64))
}

/// Mean silhouette (Rousseeuw 1987) over clips: for each, (b - a) / max(a, b) with a its mean
/// distance to its own act and b to the nearest other act. In [-1, 1]; higher is more
/// separated. Clips alone in their act count as 0. `None` with fewer than two acts.
pub fn silhouette(features: &[Vec<f64>], labels: &[usize]) -> Option<f64> {
    let classes: std::collections::BTreeSet<usize> = labels.iter().copied().collect();
    if classes.len() < 2 {
        return None;
    }
    let mut total = 0.0;
    for i in 0..features.len() {
        let mut sums: std::collections::BTreeMap<usize, (f64, usize)> = Default::default();
        for j in 0..features.len() {
            if i != j {
                let e = sums.entry(labels[j]).or_default();
                e.0 += distance(&features[i], &features[j]);
                e.1 += 1;
            }
        }
        let Some(&(own, n_own)) = sums.get(&labels[i]) else {
            continue;
        };
        if n_own == 0 {
            continue;
        }
        let a = own / n_own as f64;
        let b = sums
            .iter()
            .filter(|(c, _)| **c != labels[i])
            .map(|(_, (s, n))| s / *n as f64)
            .fold(f64::INFINITY, f64::min);
        let m = a.max(b);
        if m > 0.0 {
            total += (b - a) / m;
        }
    }
    Some(total / features.len().max(1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_and_normalisation_by_hand() {
        let rows = vec![vec![0.0, 0.0], vec![3.0, 4.0], vec![6.0, 8.0]];
        let d = distance_matrix(&rows);
        assert_eq!(d[0][1], 5.0);
        assert_eq!(d[0][2], 10.0);
        assert_eq!(d[1][1], 0.0);
        let n = normalise_columns(&rows);
        assert_eq!(n[2], vec![1.0, 1.0]);
        assert_eq!(n[1], vec![0.5, 0.5]);
    }

    #[test]
    fn separated_groups_score_high_and_mixed_groups_low() {
        // Two tight groups 10 apart: within distance 1, between about 10.
        let f = vec![vec![0.0], vec![1.0], vec![10.0], vec![11.0]];
        let separated = [0, 0, 1, 1];
        let ratio = between_within_ratio(&f, &separated).unwrap();
        assert!((ratio - 10.0).abs() < 1e-12, "{ratio}");
        // Silhouette of clip 0: a = 1, b = 10.5 -> 0.905; clip 1: a = 1, b = 9.5 -> 0.895.
        let s = silhouette(&f, &separated).unwrap();
        assert!((s - (9.5 / 10.5 + 8.5 / 9.5) / 2.0).abs() < 1e-12, "{s}");
        let mixed = [0, 1, 0, 1];
        assert!(between_within_ratio(&f, &mixed).unwrap() < 1.0);
        assert!(silhouette(&f, &mixed).unwrap() < 0.0);
        assert!(silhouette(&f, &[0, 0, 0, 0]).is_none());
    }
}
