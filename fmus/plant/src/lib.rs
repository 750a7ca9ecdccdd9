//! The CsiPmsmPlant FMU binary (being written).
