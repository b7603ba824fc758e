//! A simple table of strings, rendered as markdown, CSV or aligned plain text.

/// A table: a header row and rows of cells (all strings, already formatted).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// Column headers.
    pub headers: Vec<String>,
    /// Rows; each has as many cells as there are headers (short rows are padded).
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// An empty table with these headers.
    pub fn new<S: AsRef<str>>(headers: &[S]) -> Self {
        Self {
            headers: headers.iter().map(|h| h.as_ref().to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Append a row.
    pub fn push<S: Into<String>>(&mut self, row: impl IntoIterator<Item = S>) {
        self.rows.push(row.into_iter().map(Into::into).collect());
    }

    fn cell(&self, r: usize, c: usize) -> &str {
        self.rows[r].get(c).map(String::as_str).unwrap_or("")
    }

    /// GitHub-flavoured markdown (pipes in cells escaped).
    pub fn to_markdown(&self) -> String {
        let esc = |s: &str| s.replace('|', "\\|").replace('\n', " ");
        let mut out = String::new();
        out.push_str("| ");
        out.push_str(
            &self
                .headers
                .iter()
                .map(|h| esc(h))
                .collect::<Vec<_>>()
                .join(" | "),
        );
        out.push_str(" |\n|");
        for _ in &self.headers {
            out.push_str("---|");
        }
        out.push('\n');
        for r in 0..self.rows.len() {
            out.push_str("| ");
            let cells: Vec<String> = (0..self.headers.len())
                .map(|c| esc(self.cell(r, c)))
                .collect();
            out.push_str(&cells.join(" | "));
            out.push_str(" |\n");
        }
        out
    }

    /// CSV (RFC 4180 quoting), header first.
    pub fn to_csv(&self) -> String {
        let q = |s: &str| {
            if s.contains([',', '"', '\n']) {
                format!("\"{}\"", s.replace('"', "\"\""))
            } else {
                s.to_string()
            }
        };
        let mut out = self
            .headers
            .iter()
            .map(|h| q(h))
            .collect::<Vec<_>>()
            .join(",");
        out.push('\n');
        for r in 0..self.rows.len() {
            let cells: Vec<String> = (0..self.headers.len())
                .map(|c| q(self.cell(r, c)))
                .collect();
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out
    }

    /// The columns named by `keep` (header, new header), in that order; a name that is not a
    /// column is skipped. For a terminal view of a wide table.
    pub fn select(&self, keep: &[(&str, &str)]) -> Table {
        let cols: Vec<(usize, &str)> = keep
            .iter()
            .filter_map(|(h, new)| self.headers.iter().position(|x| x == h).map(|c| (c, *new)))
            .collect();
        Table {
            headers: cols.iter().map(|(_, new)| new.to_string()).collect(),
            rows: (0..self.rows.len())
                .map(|r| {
                    cols.iter()
                        .map(|&(c, _)| self.cell(r, c).to_string())
                        .collect()
                })
                .collect(),
        }
    }

    /// Plain text with aligned columns (for the terminal).
    pub fn to_text(&self) -> String {
        let ncol = self.headers.len();
        let width = |s: &str| s.chars().count();
        let mut w: Vec<usize> = self.headers.iter().map(|h| width(h)).collect();
        for r in 0..self.rows.len() {
            for (c, wc) in w.iter_mut().enumerate() {
                *wc = (*wc).max(width(self.cell(r, c)));
            }
        }
        let line = |cells: Vec<&str>| {
            let mut s = String::new();
            for (c, cell) in cells.iter().enumerate() {
                if c > 0 {
                    s.push_str("  ");
                }
                s.push_str(cell);
                if c + 1 < ncol {
                    s.push_str(&" ".repeat(w[c] - width(cell)));
                }
            }
            s.push('\n');
            s
        };
        let mut out = line(self.headers.iter().map(String::as_str).collect());
        let total: usize = w.iter().sum::<usize>() + 2 * ncol.saturating_sub(1);
        out.push_str(&"-".repeat(total));
        out.push('\n');
        for r in 0..self.rows.len() {
            out.push_str(&line((0..ncol).map(|c| self.cell(r, c)).collect()));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Table {
        let mut t = Table::new(&["method", "RMSE (deg)"]);
        t.push(["raw", "5.30"]);
        t.push(["imoa|x", "1.2, 0.1"]);
        t.push(["short"]);
        t
    }

    #[test]
    fn markdown() {
        let md = sample().to_markdown();
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines[0], "| method | RMSE (deg) |");
        assert_eq!(lines[1], "|---|---|");
        assert_eq!(lines[2], "| raw | 5.30 |");
        assert_eq!(lines[3], "| imoa\\|x | 1.2, 0.1 |");
        assert_eq!(lines[4], "| short |  |");
    }

    #[test]
    fn csv() {
        let csv = sample().to_csv();
        assert_eq!(
            csv,
            "method,RMSE (deg)\nraw,5.30\nimoa|x,\"1.2, 0.1\"\nshort,\n"
        );
    }

    #[test]
    fn text_is_aligned() {
        let txt = sample().to_text();
        let lines: Vec<&str> = txt.lines().collect();
        assert_eq!(lines.len(), 5);
        assert_eq!(lines[0], "method  RMSE (deg)");
        assert_eq!(lines[1], "-".repeat(18));
        assert_eq!(lines[2], "raw     5.30");
        assert_eq!(lines[3], "imoa|x  1.2, 0.1");
    }

    #[test]
    fn select_keeps_and_renames_columns_in_order() {
        let t = sample().select(&[("RMSE (deg)", "RMSE"), ("nope", "x"), ("method", "m")]);
        assert_eq!(t.headers, ["RMSE", "m"]);
        assert_eq!(t.rows[0], ["5.30", "raw"]);
        assert_eq!(t.rows[2], ["", "short"]);
    }
}
