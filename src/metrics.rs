//! Startup figures of DESIGN.md §5 computed from a trace (being written).
