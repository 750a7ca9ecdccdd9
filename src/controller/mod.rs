//! The sensorless FOC controller of DESIGN.md §4 (being written).
