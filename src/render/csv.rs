//! RFC 4180 CSV: a header row, `CRLF` line ends, fields quoted when they hold a comma, a quote or a
//! line break.

use std::fmt::Write;

/// A table with a header.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, each as long as the header.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// An empty table with these columns.
    pub fn new(header: Vec<String>) -> Self {
        Self {
            header,
            rows: Vec::new(),
        }
    }

    /// Appends a row, padded with empty fields (or cut) to the header's width.
    pub fn push(&mut self, mut row: Vec<String>) {
        row.resize(self.header.len(), String::new());
        self.rows.push(row);
    }

    /// The table as RFC 4180 text.
    pub fn to_csv(&self) -> String {
        let mut out = String::new();
        for row in std::iter::once(&self.header).chain(&self.rows) {
            for (i, field) in row.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                if field.contains([',', '"', '\r', '\n']) {
                    let _ = write!(out, "\"{}\"", field.replace('"', "\"\""));
                } else {
                    out.push_str(field);
                }
            }
            out.push_str("\r\n");
        }
        out
    }
}

/// A number as a CSV field: the shortest text that reads back as the same `f64`, with an
/// exponent below 1e-5 and from 1e16; empty when absent.
pub fn number(value: Option<f64>) -> String {
    value.map(|v| format!("{v:?}")).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quotes_only_what_needs_quoting() {
        let mut t = Table::new(vec!["a".into(), "b,c".into()]);
        t.push(vec!["say \"hi\"".into(), "1.5".into()]);
        t.push(vec!["x".into()]);
        assert_eq!(t.to_csv(), "a,\"b,c\"\r\n\"say \"\"hi\"\"\",1.5\r\nx,\r\n");
    }

    #[test]
    fn numbers_read_back_exactly() {
        assert_eq!(number(Some(0.1 + 0.2)), "0.30000000000000004");
        assert_eq!(number(Some(1.0)), "1.0");
        assert_eq!(number(Some(6.35e-12)), "6.35e-12");
        assert_eq!(number(None), "");
    }
}
