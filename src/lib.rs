//! Root package of the RG-VLMD Studio workspace: it holds the integration tests in `tests/`.
