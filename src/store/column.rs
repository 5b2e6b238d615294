//! Column plumbing: how a Rust field type maps to an Arrow column, and the `table!` macro that
//! turns one declaration (field, type, unit, doc) into the row struct, its Arrow schema and its
//! conversions to and from a `RecordBatch`. Declaring each table once keeps the schema, the
//! writer and the reader from drifting apart.

use std::collections::HashMap;
use std::sync::Arc;

use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array};
use arrow_schema::{DataType, Field, Schema, SchemaRef};

/// One column of a table's documented schema.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnSpec {
    /// Column name.
    pub name: &'static str,
    /// Arrow type.
    pub data_type: DataType,
    /// Whether nulls are allowed.
    pub nullable: bool,
    /// Unit ("" for dimensionless or text).
    pub unit: &'static str,
    /// One-line description.
    pub doc: String,
}

impl ColumnSpec {
    /// The Arrow field; a non-empty unit is attached as field metadata `unit` (a single key, so
    /// the IPC-encoded schema in the file footer is deterministic).
    pub fn field(&self) -> Field {
        let f = Field::new(self.name, self.data_type.clone(), self.nullable);
        if self.unit.is_empty() {
            f
        } else {
            f.with_metadata(HashMap::from([("unit".to_owned(), self.unit.to_owned())]))
        }
    }
}

/// A Rust field type that is stored as one Arrow column.
pub trait ColumnValue: Sized {
    /// The Arrow type of the column.
    fn data_type() -> DataType;
    /// True for `Option<_>` fields.
    const NULLABLE: bool;
    /// Builds the column from the rows' values, in row order.
    fn to_array<'a, I: Iterator<Item = &'a Self>>(values: I) -> ArrayRef
    where
        Self: 'a;
    /// Reads the column back; `Err` describes a type mismatch or an unexpected null.
    fn from_array(array: &dyn Array) -> Result<Vec<Self>, String>;
    /// The values of a column a file of an older schema does not have (see
    /// [`super::READABLE_SCHEMA_VERSIONS`]): all null for a nullable column, else `None`.
    fn absent(_rows: usize) -> Option<Vec<Self>> {
        None
    }
}

fn downcast<'a, A: 'static>(array: &'a dyn Array, want: &str) -> Result<&'a A, String> {
    array.as_any().downcast_ref::<A>().ok_or_else(|| format!("expected {want}, found {}", array.data_type()))
}

fn no_nulls(array: &dyn Array) -> Result<(), String> {
    match array.null_count() {
        0 => Ok(()),
        n => Err(format!("{n} null value(s) in a non-nullable column")),
    }
}

macro_rules! primitive_column {
    ($rust:ty, $array:ty, $dt:expr, $name:literal) => {
        impl ColumnValue for $rust {
            fn data_type() -> DataType {
                $dt
            }
            const NULLABLE: bool = false;
            fn to_array<'a, I: Iterator<Item = &'a Self>>(values: I) -> ArrayRef {
                Arc::new(<$array>::from_iter_values(values.copied()))
            }
            fn from_array(array: &dyn Array) -> Result<Vec<Self>, String> {
                let a = downcast::<$array>(array, $name)?;
                no_nulls(a)?;
                Ok(a.values().to_vec())
            }
        }
        impl ColumnValue for Option<$rust> {
            fn data_type() -> DataType {
                $dt
            }
            const NULLABLE: bool = true;
            fn to_array<'a, I: Iterator<Item = &'a Self>>(values: I) -> ArrayRef {
                Arc::new(values.copied().collect::<$array>())
            }
            fn from_array(array: &dyn Array) -> Result<Vec<Self>, String> {
                Ok(downcast::<$array>(array, $name)?.iter().collect())
            }
            fn absent(rows: usize) -> Option<Vec<Self>> {
                Some(vec![None; rows])
            }
        }
    };
}

primitive_column!(f64, Float64Array, DataType::Float64, "Float64");
primitive_column!(u32, UInt32Array, DataType::UInt32, "UInt32");
primitive_column!(u64, UInt64Array, DataType::UInt64, "UInt64");

impl ColumnValue for String {
    fn data_type() -> DataType {
        DataType::Utf8
    }
    const NULLABLE: bool = false;
    fn to_array<'a, I: Iterator<Item = &'a Self>>(values: I) -> ArrayRef {
        Arc::new(StringArray::from_iter_values(values))
    }
    fn from_array(array: &dyn Array) -> Result<Vec<Self>, String> {
        let a = downcast::<StringArray>(array, "Utf8")?;
        no_nulls(a)?;
        Ok(a.iter().map(|s| s.unwrap_or_default().to_owned()).collect())
    }
}

impl ColumnValue for Option<String> {
    fn data_type() -> DataType {
        DataType::Utf8
    }
    const NULLABLE: bool = true;
    fn to_array<'a, I: Iterator<Item = &'a Self>>(values: I) -> ArrayRef {
        Arc::new(values.map(|v| v.as_deref()).collect::<StringArray>())
    }
    fn absent(rows: usize) -> Option<Vec<Self>> {
        Some(vec![None; rows])
    }
    fn from_array(array: &dyn Array) -> Result<Vec<Self>, String> {
        Ok(downcast::<StringArray>(array, "Utf8")?.iter().map(|s| s.map(str::to_owned)).collect())
    }
}

/// A table: a row type with a fixed, documented schema.
pub trait Table: Sized {
    /// Table name: the folder or file stem under the results directory, and `wlppm.table`.
    const NAME: &'static str;
    /// The documented columns, in file order.
    fn columns() -> Vec<ColumnSpec>;
    /// The Arrow schema (no schema-level metadata; file metadata goes in the Parquet footer).
    fn schema() -> SchemaRef {
        Arc::new(Schema::new(Self::columns().iter().map(ColumnSpec::field).collect::<Vec<_>>()))
    }
    /// The rows as one record batch.
    fn to_batch(rows: &[Self]) -> Result<RecordBatch, String>;
    /// Rows from a batch whose schema has been checked against [`Table::columns`].
    fn from_batch(batch: &RecordBatch) -> Result<Vec<Self>, String>;
}

/// Declares a row struct with documented fields plus its [`Table`] implementation.
/// Each field is `/// doc` `name: Type ["unit"]`.
macro_rules! table {
    (
        $(#[doc = $sdoc:literal])*
        $name:ident = $table:literal {
            $( $(#[doc = $doc:literal])* $field:ident : $ty:ty [$unit:literal] ),* $(,)?
        }
    ) => {
        $(#[doc = $sdoc])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $name {
            $( $(#[doc = $doc])* pub $field: $ty, )*
        }

        impl $crate::store::column::Table for $name {
            const NAME: &'static str = $table;

            fn columns() -> Vec<$crate::store::column::ColumnSpec> {
                vec![$(
                    $crate::store::column::ColumnSpec {
                        name: stringify!($field),
                        data_type: <$ty as $crate::store::column::ColumnValue>::data_type(),
                        nullable: <$ty as $crate::store::column::ColumnValue>::NULLABLE,
                        unit: $unit,
                        doc: concat!($($doc),*).trim().to_owned(),
                    }
                ),*]
            }

            fn to_batch(rows: &[Self]) -> Result<arrow_array::RecordBatch, String> {
                let columns: Vec<arrow_array::ArrayRef> = vec![$(
                    <$ty as $crate::store::column::ColumnValue>::to_array(rows.iter().map(|r| &r.$field))
                ),*];
                arrow_array::RecordBatch::try_new(<Self as $crate::store::column::Table>::schema(), columns)
                    .map_err(|e| e.to_string())
            }

            fn from_batch(batch: &arrow_array::RecordBatch) -> Result<Vec<Self>, String> {
                $(
                    let $field = match batch.column_by_name(stringify!($field)) {
                        Some(col) => <$ty as $crate::store::column::ColumnValue>::from_array(col.as_ref())
                            .map_err(|e| format!("column `{}`: {e}", stringify!($field)))?,
                        // A trailing nullable column added since the file's schema version.
                        None => <$ty as $crate::store::column::ColumnValue>::absent(batch.num_rows())
                            .ok_or_else(|| format!("column `{}` missing", stringify!($field)))?,
                    }
                    .into_iter();
                )*
                $( let mut $field = $field; )*
                let mut rows = Vec::with_capacity(batch.num_rows());
                for _ in 0..batch.num_rows() {
                    rows.push($name { $( $field: $field.next().ok_or("short column")?, )* });
                }
                Ok(rows)
            }
        }
    };
}

pub(crate) use table;
