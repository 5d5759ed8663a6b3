//! CSV tables, written and read through the `csv` crate alone (RFC 4180): a
//! cell with a comma, a double quote or a line break is quoted, inner
//! quotes doubled, so every row of a table has as many cells as its header
//! whatever the names in it. Rows end in `\n`. The trace CSV, the readings
//! CSV and the sweep CSV are all written by [`write`] and read back by
//! [`read`].

/// The text of a CSV table with these rows (the header first).
pub fn write<R, C>(rows: R) -> String
where
    R: IntoIterator<Item = C>,
    C: IntoIterator,
    C::Item: AsRef<[u8]>,
{
    let mut writer = csv::WriterBuilder::new()
        .flexible(true)
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    for row in rows {
        writer
            .write_record(row)
            .expect("writing into memory cannot fail");
    }
    let bytes = writer
        .into_inner()
        .expect("flushing into memory cannot fail");
    String::from_utf8(bytes).expect("cells written from text are text")
}

/// The rows of a CSV table, each with the line it starts on (from 1);
/// blank lines and comment lines (opening with `#`, as a trace CSV's
/// provenance does) are skipped, rows may differ in length (the caller says
/// what it expects). Text in memory, and flexible rows, give the reader
/// nothing to fail on (it fails only on I/O and on bytes that are not
/// UTF-8).
pub fn read(text: &str) -> Vec<(usize, Vec<String>)> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes())
        .records()
        .map_while(Result::ok)
        .map(|row| {
            let line = row.position().map_or(0, csv::Position::line) as usize;
            (line, row.iter().map(str::to_string).collect())
        })
        .collect()
}
