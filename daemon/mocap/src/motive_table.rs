//! The layout of an OptiTrack Motive CSV export (format 1.2x), shared by the rigid-body and the
//! marker readers.
//!
//! Line 1 is a list of key/value pairs (`Format Version,1.22,...,Capture Frame Rate,120.000000,
//! ...,Rotation Type,Quaternion,Length Units,Meters,...`). Then come the header rows, in Motive's
//! order: *Type* (`Rigid Body`, `Marker`, `Rigid Body Marker`, ...), *Name*, *ID*, the *property*
//! row (`Rotation`, `Position`, `Mean Marker Error`, ...), and the column-name row that starts
//! with `Frame` (`Frame,Time (Seconds),X,Y,Z,W,...`). Blank lines may appear anywhere in the
//! header. Columns are found by these rows, never by fixed offsets, so any set of assets, any
//! extra statistics columns and any number of header lines work: the Type row is the first header
//! row with a non-empty cell past the first two columns, the Name row the header row after it,
//! and the property row the one just above the `Frame` row.

use crate::error::{ErrorKind, Location, MocapError};
use crate::recording::LengthUnit;
use csv::StringRecord;
use std::path::{Path, PathBuf};

/// One column of the export, described by the header rows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Column {
    /// The Type row: "Rigid Body", "Marker", "Rigid Body Marker", ...
    pub kind: String,
    /// The Name row: the asset or marker name.
    pub name: String,
    /// The property row: "Rotation", "Position", "Mean Marker Error", ...
    pub property: String,
    /// The column-name row: "X", "Y", "Z", "W", ...
    pub axis: String,
}

/// A parsed export: header values, the column table and the raw data rows with their lines.
#[derive(Debug)]
pub(crate) struct MotiveTable {
    pub path: PathBuf,
    /// Key/value pairs of line 1, with the 1-based column of each value.
    pub entries: Vec<(String, String, usize)>,
    pub rate_hz: f64,
    pub length_unit: LengthUnit,
    pub columns: Vec<Column>,
    /// Data rows and their 1-based line numbers.
    pub rows: Vec<(u64, StringRecord)>,
}

impl MotiveTable {
    pub fn read(path: &Path) -> Result<MotiveTable, MocapError> {
        let bytes = std::fs::read(path)
            .map_err(|e| MocapError::new(path, Location::File, ErrorKind::Io(e)))?;
        // One CSV record per text line (Motive never puts a line break inside a cell), so that
        // line numbers are exact: the csv crate's own positions are unreliable across CRLF and
        // blank lines. One reader is kept and moved to each line's start (building a reader
        // per line costs more than parsing the whole file).
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(std::io::Cursor::new(bytes.as_slice()));
        let mut records = Vec::new();
        let mut offset = 0usize;
        for (index, raw) in bytes.split(|&b| b == b'\n').enumerate() {
            let line = index as u64 + 1;
            let start = offset;
            offset += raw.len() + 1;
            if raw.iter().all(u8::is_ascii_whitespace) {
                continue;
            }
            let mut position = csv::Position::new();
            position
                .set_byte(start as u64)
                .set_line(line)
                .set_record(index as u64);
            let csv_error = |e: csv::Error| {
                MocapError::new(path, Location::Line { line }, ErrorKind::Csv(e.to_string()))
            };
            reader.seek(position).map_err(csv_error)?;
            let mut record = StringRecord::new();
            if reader.read_record(&mut record).map_err(csv_error)? {
                records.push((line, record));
            }
        }
        let mut records = records.into_iter();
        let Some((first_line, format_line)) = records.next() else {
            return Err(MocapError::new(
                path,
                Location::File,
                ErrorKind::NotMotiveCsv {
                    found: String::new(),
                },
            ));
        };
        if format_line.get(0).map(str::trim) != Some("Format Version") {
            return Err(MocapError::cell(
                path,
                first_line,
                1,
                ErrorKind::NotMotiveCsv {
                    found: format_line.get(0).unwrap_or("").to_string(),
                },
            ));
        }
        let entries: Vec<(String, String, usize)> = format_line
            .iter()
            .collect::<Vec<_>>()
            .chunks(2)
            .enumerate()
            .filter(|(_, kv)| kv.len() == 2 && !kv[0].trim().is_empty())
            .map(|(i, kv)| {
                (
                    kv[0].trim().to_string(),
                    kv[1].trim().to_string(),
                    2 * i + 2,
                )
            })
            .collect();
        let entry = |key: &str| entries.iter().find(|(k, _, _)| k == key);

        // Export Frame Rate is the rate of the rows; Capture Frame Rate is the take's.
        let (rate_key, rate_value, rate_column) =
            match (entry("Export Frame Rate"), entry("Capture Frame Rate")) {
                (Some(e), _) => ("Export Frame Rate", e.1.clone(), e.2),
                (None, Some(e)) => ("Capture Frame Rate", e.1.clone(), e.2),
                (None, None) => {
                    return Err(MocapError::new(
                        path,
                        Location::Line { line: first_line },
                        ErrorKind::MissingHeaderKey {
                            key: "Capture Frame Rate",
                        },
                    ));
                }
            };
        let rate_hz = rate_value
            .parse::<f64>()
            .ok()
            .filter(|r| r.is_finite() && *r > 0.0)
            .ok_or_else(|| {
                MocapError::cell(
                    path,
                    first_line,
                    rate_column,
                    ErrorKind::BadHeaderValue {
                        key: rate_key,
                        value: rate_value.clone(),
                        why: "not a positive number",
                    },
                )
            })?;
        let length_unit = match entry("Length Units") {
            None => {
                return Err(MocapError::new(
                    path,
                    Location::Line { line: first_line },
                    ErrorKind::MissingHeaderKey {
                        key: "Length Units",
                    },
                ));
            }
            Some((_, value, column)) => LengthUnit::parse(value).ok_or_else(|| {
                MocapError::cell(
                    path,
                    first_line,
                    *column,
                    ErrorKind::UnsupportedLengthUnit {
                        unit: value.clone(),
                    },
                )
            })?,
        };

        // Header rows up to the column-name row that starts with "Frame".
        let mut header_rows: Vec<(u64, StringRecord)> = Vec::new();
        let mut names_row = None;
        for (line, record) in records.by_ref() {
            if record.get(0).map(str::trim) == Some("Frame") {
                names_row = Some((line, record));
                break;
            }
            if record.iter().any(|c| !c.trim().is_empty()) {
                header_rows.push((line, record));
            }
        }
        let Some((names_line, names_row)) = names_row else {
            return Err(MocapError::new(
                path,
                Location::File,
                ErrorKind::MissingHeaderRow {
                    row: "column-name (Frame, Time, X, Y, ...)",
                },
            ));
        };
        let has_asset_cells = |r: &StringRecord| r.iter().skip(2).any(|c| !c.trim().is_empty());
        let type_index = header_rows
            .iter()
            .position(|(_, r)| has_asset_cells(r))
            .ok_or_else(|| {
                MocapError::new(
                    path,
                    Location::Line { line: names_line },
                    ErrorKind::MissingHeaderRow { row: "Type" },
                )
            })?;
        let missing = |row: &'static str| {
            MocapError::new(
                path,
                Location::Line { line: names_line },
                ErrorKind::MissingHeaderRow { row },
            )
        };
        let name_row = header_rows
            .get(type_index + 1)
            .ok_or_else(|| missing("Name"))?;
        let property_row = header_rows
            .last()
            .filter(|_| header_rows.len() > type_index + 2)
            .filter(|(_, r)| r.iter().any(|c| c.trim() == "Position"))
            .ok_or_else(|| missing("property (Rotation/Position)"))?;
        let type_row = &header_rows[type_index].1;
        let cell = |r: &StringRecord, i: usize| r.get(i).unwrap_or("").trim().to_string();
        let columns = (0..names_row.len())
            .map(|i| Column {
                kind: cell(type_row, i),
                name: cell(&name_row.1, i),
                property: cell(&property_row.1, i),
                axis: cell(&names_row, i),
            })
            .collect();
        let rows = records.filter(|(_, r)| r.iter().any(|c| !c.trim().is_empty()));
        Ok(MotiveTable {
            path: path.to_path_buf(),
            entries,
            rate_hz,
            length_unit,
            columns,
            rows: rows.collect(),
        })
    }

    /// The value of a line-1 key and its column.
    pub fn entry(&self, key: &str) -> Option<(&str, usize)> {
        self.entries
            .iter()
            .find(|(k, _, _)| k == key)
            .map(|(_, v, c)| (v.as_str(), *c))
    }

    /// The 0-based index of the column of `kind`/`name`/`property`/`axis`; several matches mean
    /// the asset appears twice.
    pub fn find(&self, kind: &str, name: &str, property: &str, axis: &str) -> Vec<usize> {
        self.columns
            .iter()
            .enumerate()
            .filter(|(_, c)| {
                c.kind == kind && c.name == name && c.property == property && c.axis == axis
            })
            .map(|(i, _)| i)
            .collect()
    }

    /// Whether any column belongs to this asset.
    pub fn find_any(&self, kind: &str, name: &str) -> bool {
        self.columns
            .iter()
            .any(|c| c.kind == kind && c.name == name)
    }

    /// Distinct names of the columns of one Type, in file order.
    pub fn names_of_kind(&self, kind: &str) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        for c in self.columns.iter().filter(|c| c.kind == kind) {
            if !names.contains(&c.name) {
                names.push(c.name.clone());
            }
        }
        names
    }

    /// Checks one data row's cell count and its Frame/Time cells, returning the frame number and
    /// time. `previous` is the previous row's frame number and `first` the first row's (frame,
    /// time), for the consecutiveness and timing checks.
    pub fn frame_and_time(
        &self,
        line: u64,
        row: &StringRecord,
        previous: Option<u64>,
        first: Option<(u64, f64)>,
    ) -> Result<(u64, f64), MocapError> {
        let expected = self.columns.len();
        if row.len() < expected {
            return Err(MocapError::cell(
                &self.path,
                line,
                row.len() + 1,
                ErrorKind::TruncatedRow {
                    cells: row.len(),
                    expected,
                },
            ));
        }
        if let Some(extra) = row.iter().skip(expected).position(|c| !c.trim().is_empty()) {
            return Err(MocapError::cell(
                &self.path,
                line,
                expected + extra + 1,
                ErrorKind::ExtraCells {
                    cells: row.len(),
                    expected,
                },
            ));
        }
        let frame_cell = row.get(0).unwrap_or("").trim();
        let frame: u64 = frame_cell.parse().map_err(|_| {
            MocapError::cell(
                &self.path,
                line,
                1,
                ErrorKind::NotANumber {
                    cell: frame_cell.to_string(),
                },
            )
        })?;
        if let Some(previous) = previous
            && frame != previous + 1
        {
            return Err(MocapError::cell(
                &self.path,
                line,
                1,
                ErrorKind::FrameNumberNotConsecutive {
                    previous,
                    found: frame,
                },
            ));
        }
        let time = self.number(line, row, 1)?.ok_or_else(|| {
            MocapError::cell(
                &self.path,
                line,
                2,
                ErrorKind::NotANumber {
                    cell: String::new(),
                },
            )
        })?;
        if let Some((first_frame, first_time)) = first {
            let expected_s = first_time + (frame - first_frame) as f64 / self.rate_hz;
            // Half a frame: Motive prints times with 6 decimals, far finer than that.
            if (time - expected_s).abs() > 0.5 / self.rate_hz {
                return Err(MocapError::cell(
                    &self.path,
                    line,
                    2,
                    ErrorKind::TimeMismatch {
                        time_s: time,
                        expected_s,
                        rate_hz: self.rate_hz,
                    },
                ));
            }
        }
        Ok((frame, time))
    }

    /// The number in a cell (0-based `column`); `None` for an empty cell (an occlusion).
    pub fn number(
        &self,
        line: u64,
        row: &StringRecord,
        column: usize,
    ) -> Result<Option<f64>, MocapError> {
        let text = row.get(column).unwrap_or("").trim();
        if text.is_empty() {
            return Ok(None);
        }
        let value: f64 = text.parse().map_err(|_| {
            MocapError::cell(
                &self.path,
                line,
                column + 1,
                ErrorKind::NotANumber {
                    cell: text.to_string(),
                },
            )
        })?;
        if !value.is_finite() {
            return Err(MocapError::cell(
                &self.path,
                line,
                column + 1,
                ErrorKind::NonFinite {
                    cell: text.to_string(),
                },
            ));
        }
        Ok(Some(value))
    }
}
