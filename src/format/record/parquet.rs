//! Tables as Apache Parquet: the population table beside its CSV, typed (integers as
//! INT64, numbers as DOUBLE, booleans as BOOLEAN, text as UTF-8 BYTE_ARRAY), every column
//! optional (an empty CSV cell is a null).
//!
//! The bytes are a function of the table alone: a fixed `created_by`, no key–value metadata
//! or timestamps (Parquet has none of its own), no compression, one row group, the parquet
//! crate's default encodings and page statistics. So a table merged from shards, whose cells
//! are the shards' CSV text, gives the same file as the single run, whose cells were
//! numbers: the values are parsed from the text the CSV holds ([`CsvFloat`]'s shortest
//! round-trip form), which gives back the same `f64` bit for bit.
//!
//! [`CsvFloat`]: super::CsvFloat

use super::{write_atomically, write_error, RecordError};
use ::parquet::basic::{ConvertedType, Repetition, Type as PhysicalType};
use ::parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use ::parquet::file::properties::WriterProperties;
use ::parquet::file::writer::SerializedFileWriter;
use ::parquet::schema::types::Type;
use std::path::Path;
use std::sync::Arc;

/// The type of one Parquet column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnType {
    /// A whole number, INT64.
    Int64,
    /// A number, DOUBLE.
    Float64,
    /// `true` / `false`, BOOLEAN.
    Boolean,
    /// Text, BYTE_ARRAY annotated UTF8.
    Text,
}

impl ColumnType {
    /// The narrowest type that holds every non-empty cell of a column (`None` when every
    /// cell is empty): Int64 when every cell is an optional minus and digits, Float64 when
    /// every cell parses as a number, Boolean when every one is `true` or `false`, else Text.
    pub fn infer<'a>(cells: impl IntoIterator<Item = &'a str>) -> Option<ColumnType> {
        let cells: Vec<&str> = cells.into_iter().filter(|c| !c.is_empty()).collect();
        if cells.is_empty() {
            return None;
        }
        let all = |f: &dyn Fn(&str) -> bool| cells.iter().all(|c| f(c));
        Some(if all(&|c| is_integer(c) && c.parse::<i64>().is_ok()) {
            ColumnType::Int64
        } else if all(&|c| c.parse::<f64>().is_ok()) {
            ColumnType::Float64
        } else if all(&|c| c == "true" || c == "false") {
            ColumnType::Boolean
        } else {
            ColumnType::Text
        })
    }
}

fn is_integer(c: &str) -> bool {
    let digits = c.strip_prefix('-').unwrap_or(c);
    !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())
}

/// What goes in the file's `created_by`: fixed, so the bytes do not change with the
/// parquet crate's version.
pub const CREATED_BY: &str = "svasim";

/// Writes `rows` (text cells, as the CSV holds them) under `header` with the column
/// `types` to `path`, atomically. A cell that does not parse as its column's type is an
/// error naming the row and column, never a silent null.
pub fn write_parquet(
    path: &Path,
    header: &[String],
    types: &[ColumnType],
    rows: &[Vec<String>],
) -> Result<(), RecordError> {
    let invalid = |reason: String| RecordError::InvalidLog {
        path: path.to_owned(),
        reason,
    };
    if header.len() != types.len() {
        return Err(invalid(format!(
            "{} column types for {} columns",
            types.len(),
            header.len()
        )));
    }
    if let Some((i, r)) = rows
        .iter()
        .enumerate()
        .find(|(_, r)| r.len() != header.len())
    {
        return Err(invalid(format!(
            "row {} has {} cells for {} columns",
            i + 1,
            r.len(),
            header.len()
        )));
    }
    let parquet_error =
        |e: parquet::errors::ParquetError| write_error(path, std::io::Error::other(e.to_string()));
    let fields = header
        .iter()
        .zip(types)
        .map(|(name, t)| {
            let (physical, converted) = match t {
                ColumnType::Int64 => (PhysicalType::INT64, ConvertedType::NONE),
                ColumnType::Float64 => (PhysicalType::DOUBLE, ConvertedType::NONE),
                ColumnType::Boolean => (PhysicalType::BOOLEAN, ConvertedType::NONE),
                ColumnType::Text => (PhysicalType::BYTE_ARRAY, ConvertedType::UTF8),
            };
            Type::primitive_type_builder(name, physical)
                .with_repetition(Repetition::OPTIONAL)
                .with_converted_type(converted)
                .build()
                .map(Arc::new)
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(parquet_error)?;
    let schema = Arc::new(
        Type::group_type_builder("schema")
            .with_fields(fields)
            .build()
            .map_err(parquet_error)?,
    );
    let props = Arc::new(
        WriterProperties::builder()
            .set_created_by(CREATED_BY.into())
            // One row group whatever the table's length (the default splits at 1 Mi rows).
            .set_max_row_group_size(rows.len().max(1))
            .build(),
    );
    // Parse every column before creating the file: a bad cell leaves nothing behind.
    let columns = (0..header.len())
        .map(|c| {
            parse_column(rows, c, types[c]).map_err(|(r, why)| {
                invalid(format!("row {}, column '{}': {why}", r + 1, header[c]))
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    write_atomically(path, |tmp| {
        let file = std::fs::File::create_new(tmp).map_err(|e| write_error(path, e))?;
        let mut w = SerializedFileWriter::new(file, schema, props).map_err(parquet_error)?;
        let mut group = w.next_row_group().map_err(parquet_error)?;
        let mut columns = columns.into_iter();
        while let Some(mut col) = group.next_column().map_err(parquet_error)? {
            let Some(values) = columns.next() else {
                break;
            };
            let written = match values {
                Values::Int64(v, d) => col.typed::<Int64Type>().write_batch(&v, Some(&d), None),
                Values::Float64(v, d) => col.typed::<DoubleType>().write_batch(&v, Some(&d), None),
                Values::Boolean(v, d) => col.typed::<BoolType>().write_batch(&v, Some(&d), None),
                Values::Text(v, d) => col.typed::<ByteArrayType>().write_batch(&v, Some(&d), None),
            };
            written.map_err(parquet_error)?;
            col.close().map_err(parquet_error)?;
        }
        group.close().map_err(parquet_error)?;
        let file = w.into_inner().map_err(parquet_error)?;
        file.sync_all().map_err(|e| write_error(path, e))
    })
}

/// One column's non-null values and its definition levels (1: a value, 0: null).
enum Values {
    Int64(Vec<i64>, Vec<i16>),
    Float64(Vec<f64>, Vec<i16>),
    Boolean(Vec<bool>, Vec<i16>),
    Text(Vec<ByteArray>, Vec<i16>),
}

fn parse_column(rows: &[Vec<String>], c: usize, t: ColumnType) -> Result<Values, (usize, String)> {
    fn collect<T>(
        rows: &[Vec<String>],
        c: usize,
        parse: impl Fn(&str) -> Option<T>,
        what: &str,
    ) -> Result<(Vec<T>, Vec<i16>), (usize, String)> {
        let mut values = Vec::with_capacity(rows.len());
        let mut defs = Vec::with_capacity(rows.len());
        for (r, row) in rows.iter().enumerate() {
            let cell = row[c].as_str();
            if cell.is_empty() {
                defs.push(0);
                continue;
            }
            values.push(parse(cell).ok_or_else(|| (r, format!("'{cell}' is not {what}")))?);
            defs.push(1);
        }
        Ok((values, defs))
    }
    Ok(match t {
        ColumnType::Int64 => {
            let (v, d) = collect(rows, c, |s| s.parse().ok(), "a whole number")?;
            Values::Int64(v, d)
        }
        ColumnType::Float64 => {
            let (v, d) = collect(rows, c, |s| s.parse().ok(), "a number")?;
            Values::Float64(v, d)
        }
        ColumnType::Boolean => {
            let (v, d) = collect(
                rows,
                c,
                |s| match s {
                    "true" => Some(true),
                    "false" => Some(false),
                    _ => None,
                },
                "true or false",
            )?;
            Values::Boolean(v, d)
        }
        ColumnType::Text => {
            let (v, d) = collect(rows, c, |s| Some(ByteArray::from(s)), "text")?;
            Values::Text(v, d)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn types_are_inferred_from_the_text() {
        assert_eq!(ColumnType::infer(["1", "-20", ""]), Some(ColumnType::Int64));
        assert_eq!(ColumnType::infer(["1", "2.5"]), Some(ColumnType::Float64));
        assert_eq!(
            ColumnType::infer(["70.0", "NaN"]),
            Some(ColumnType::Float64)
        );
        assert_eq!(
            ColumnType::infer(["true", "false"]),
            Some(ColumnType::Boolean)
        );
        assert_eq!(ColumnType::infer(["sva", "1"]), Some(ColumnType::Text));
        assert_eq!(ColumnType::infer(["", ""]), None);
    }
}
