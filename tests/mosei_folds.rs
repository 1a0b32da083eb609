//! The official CMU-MOSEI folds in ../shared read through the engine (RGVLMD_SHARED set).

mod common;

#[test]
fn official_folds_read_with_their_sizes() {
    let Some(path) = common::shared_file("data/mosei/cmu_mosei_std_folds.json") else {
        eprintln!("RGVLMD_SHARED not set: official folds not read");
        return;
    };
    let folds = engine::affect::csd::read_folds(&path).unwrap();
    assert_eq!(
        (folds.train.len(), folds.valid.len(), folds.test.len()),
        (2249, 300, 678)
    );
    assert!(
        folds.train.iter().all(|v| !folds.test.contains(v)),
        "train and test videos are disjoint"
    );
    assert!(folds.train.contains(&"hh04W3xXa5s".to_string()));
}
