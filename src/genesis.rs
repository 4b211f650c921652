//! Specimen genesis (being written).
