//! The CSI-fed PMSM drive plant of DESIGN.md §3 (being written).
