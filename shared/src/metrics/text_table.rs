//! Plain text tables of the summaries and reports people read at the terminal: columns
//! aligned by comfy-table, no borders, numbers right-aligned, the first column left,
//! lines starting at column 0 and without trailing blanks. One layout for every table
//! `sim`, `run`, `report` and `sweep report` print.

use comfy_table::{presets, CellAlignment, ContentArrangement, Table};

/// `rows` under `header` (a header cell may hold a second line, e.g. its unit), each
/// line ending in a newline.
pub fn text_table<H, R, C>(header: H, rows: R) -> String
where
    H: IntoIterator,
    H::Item: Into<comfy_table::Cell>,
    R: IntoIterator<Item = C>,
    C: IntoIterator,
    C::Item: Into<comfy_table::Cell>,
{
    let mut table = Table::new();
    table
        .load_style(presets::NOTHING)
        .set_content_arrangement(ContentArrangement::Disabled)
        .set_header(
            header
                .into_iter()
                .map(Into::into)
                .collect::<Vec<comfy_table::Cell>>(),
        );
    for row in rows {
        table.add_row(
            row.into_iter()
                .map(Into::into)
                .collect::<Vec<comfy_table::Cell>>(),
        );
    }
    for column in table.column_iter_mut().skip(1) {
        column.set_cell_alignment(CellAlignment::Right);
    }
    let mut out = String::new();
    // No borders: the padding's first space is dropped, so lines start at column 0.
    for line in table.lines() {
        out.push_str(line.strip_prefix(' ').unwrap_or(&line).trim_end());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_align_numbers_right_and_the_first_left() {
        let t = text_table(
            ["name", "value\n[m]"],
            [["a", "1.5"], ["long name", "-12.25"]],
        );
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 4, "{t}");
        assert!(
            lines[0].starts_with("name") && lines[1].trim_end().ends_with("[m]"),
            "{t}"
        );
        assert!(
            lines[2].starts_with("a ") && lines[2].ends_with(" 1.5"),
            "{t}"
        );
        assert!(
            lines[3].starts_with("long name") && lines[3].ends_with("-12.25"),
            "{t}"
        );
        // Right-aligned: every value ends in the same column.
        assert_eq!(lines[2].len(), lines[3].len(), "{t}");
    }
}
