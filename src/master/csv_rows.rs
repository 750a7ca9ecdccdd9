//! Rows of numbers as CSV: the one writer behind the co-simulation trace
//! (`master::cosim::Trace`, round-trip `{:?}` form) and the direct closed loop's
//! (`sim::LoopTrace`, `{}` form).
//!
//! Owns only how a row of `f64` becomes CSV fields (formatted once into one buffer, handed
//! to the `csv` crate). Must not know what the columns mean.

use std::fmt::Write as _;
use std::io;

/// How each value is written.
#[derive(Clone, Copy, Debug)]
pub enum NumberForm {
    /// Rust's `{}` (shortest form that reads back; `1e21`, `NaN`, `inf`).
    Display,
    /// Rust's round-trip `{:?}` (always with a decimal point or exponent: `1.0`).
    Debug,
}

/// A CSV writer of a header and rows of numbers.
pub struct CsvRows<W: io::Write> {
    out: csv::Writer<W>,
    form: NumberForm,
    text: String,
    ends: Vec<usize>,
}

impl<W: io::Write> CsvRows<W> {
    /// Starts the file with its header line.
    pub fn new<I, T>(w: W, header: I, form: NumberForm) -> Result<Self, csv::Error>
    where
        I: IntoIterator<Item = T>,
        T: AsRef<[u8]>,
    {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(header)?;
        Ok(CsvRows { out, form, text: String::new(), ends: Vec::new() })
    }

    /// One row.
    pub fn row(&mut self, values: impl IntoIterator<Item = f64>) -> Result<(), csv::Error> {
        self.text.clear();
        self.ends.clear();
        for x in values {
            match self.form {
                NumberForm::Display => write!(self.text, "{x}"),
                NumberForm::Debug => write!(self.text, "{x:?}"),
            }
            .expect("writing to a String cannot fail");
            self.ends.push(self.text.len());
        }
        let (text, mut start) = (&self.text, 0);
        self.out.write_record(self.ends.iter().map(|&end| {
            let field = &text[start..end];
            start = end;
            field
        }))
    }

    /// Flushes what is written.
    pub fn finish(mut self) -> io::Result<()> {
        self.out.flush()
    }
}
