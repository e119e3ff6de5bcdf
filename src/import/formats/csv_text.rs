//! CSV: comma-separated text, one named column per channel.

use super::{Format, FormatError, Table, finish};

/// The first row names the columns; a column with an empty header cell is skipped, so
/// index or comment columns can be blanked out rather than deleted. Row numbers in errors
/// are file line numbers, with the header on line 1.
pub(super) fn parse_csv(bytes: &[u8], file: &str) -> Result<Table, FormatError> {
    let csv_err = |e: csv::Error| FormatError::Csv {
        file: file.to_string(),
        reason: e.to_string(),
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .delimiter(b',')
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = reader.headers().map_err(csv_err)?.clone();
    let mut columns: Vec<(usize, String)> = Vec::new();
    for (i, h) in headers.iter().enumerate() {
        if h.is_empty() {
            continue;
        }
        if columns.iter().any(|(_, n)| n == h) {
            return Err(FormatError::CsvDuplicateHeader {
                file: file.to_string(),
                name: h.to_string(),
            });
        }
        columns.push((i, h.to_string()));
    }
    if columns.is_empty() {
        return Err(FormatError::NoChannels {
            file: file.to_string(),
            format: Format::Csv.as_str(),
            hint: "the first row must name the columns, e.g. 'time,accel'",
        });
    }
    let mut data: Vec<Vec<f64>> = vec![Vec::new(); columns.len()];
    let mut rows = 0usize;
    for (k, record) in reader.records().enumerate() {
        let record = record.map_err(csv_err)?;
        let row = record.position().map(|p| p.line()).unwrap_or(k as u64 + 2);
        if record.len() != headers.len() {
            return Err(FormatError::CsvRagged {
                file: file.to_string(),
                row,
                expected: headers.len(),
                found: record.len(),
            });
        }
        for ((idx, name), out) in columns.iter().zip(data.iter_mut()) {
            let text = record.get(*idx).unwrap_or("");
            let v: f64 = text.parse().map_err(|_| FormatError::CsvNotNumber {
                file: file.to_string(),
                row,
                column: name.clone(),
                text: text.to_string(),
            })?;
            out.push(v);
        }
        rows += 1;
    }
    if rows == 0 {
        return Err(FormatError::NoDataRows {
            file: file.to_string(),
        });
    }
    let channels = columns.into_iter().map(|(_, n)| n).zip(data).collect();
    finish(Format::Csv, file, channels, Vec::new(), None, "")
}
