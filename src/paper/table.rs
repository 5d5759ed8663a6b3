//! The report's Markdown tables, built in one place: every cell escaped
//! the same way, and a column with nothing in it left out (a column whose
//! every cell is empty or [`NONE`] says nothing, Issue 15 item 8).

/// What a cell shows where there is no value.
pub const NONE: &str = "—";

/// A Markdown table: a header and rows of cells, already formatted.
#[derive(Debug, Clone, Default)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these column headings and no rows.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        Self {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row; a row shorter than the header is padded with empty
    /// cells.
    pub fn row<S: Into<String>>(&mut self, cells: impl IntoIterator<Item = S>) {
        let mut cells: Vec<String> = cells.into_iter().map(Into::into).collect();
        cells.resize(cells.len().max(self.header.len()), String::new());
        self.rows.push(cells);
    }

    /// Whether column `c` has a value in some row (a table without rows
    /// keeps every column).
    fn shows(&self, c: usize) -> bool {
        self.rows.is_empty()
            || self.rows.iter().any(|r| {
                let cell = r.get(c).map_or("", |s| s.trim());
                !cell.is_empty() && cell != NONE
            })
    }

    /// The table as Markdown, one line each for the header, the rule and
    /// every row, each ending in a newline; columns with nothing in them
    /// are left out.
    pub fn markdown(&self) -> String {
        let keep: Vec<usize> = (0..self.header.len()).filter(|c| self.shows(*c)).collect();
        let line = |cells: &[String]| {
            let picked: Vec<&str> = keep
                .iter()
                .map(|c| cells.get(*c).map_or("", String::as_str))
                .collect();
            format!("| {} |\n", picked.join(" | "))
        };
        let mut md = line(&self.header);
        md += &format!("|{}\n", "---|".repeat(keep.len()));
        for r in &self.rows {
            md += &line(r);
        }
        md
    }
}

/// `text` as a table cell: a `|` in it escaped.
pub fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

/// `v` shown as `kind`, or [`NONE`] where there is no value.
pub fn or_none(v: Option<f64>, kind: crate::present::Quantity) -> String {
    v.map_or_else(|| NONE.into(), |v| crate::present::show(v, kind))
}
