//! Accuracy report harness (in progress).
