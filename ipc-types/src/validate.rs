//! Typed validation errors and the checks shared by the message types.

/// Why a received sample must not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValidationError {
    /// A count field is larger than its array.
    #[error("{field} = {count} exceeds the capacity {capacity}")]
    CountOverCapacity {
        /// The count field.
        field: &'static str,
        /// Its value.
        count: u64,
        /// The capacity it must not exceed.
        capacity: u64,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("{field} is not finite ({value})")]
    NotFinite {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A value is outside its allowed range.
    #[error("{field} = {value} is out of range: must be {expected}")]
    OutOfRange {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// An enumeration or flag field holds an unknown code.
    #[error("{field} holds the unknown code {code}")]
    BadCode {
        /// The field.
        field: &'static str,
        /// The code.
        code: u32,
    },
}

pub(crate) fn check_finite(field: &'static str, value: f64) -> Result<(), ValidationError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ValidationError::NotFinite { field, value })
    }
}

pub(crate) fn check_finite_all(field: &'static str, values: &[f64]) -> Result<(), ValidationError> {
    values.iter().try_for_each(|&v| check_finite(field, v))
}

pub(crate) fn check_count(
    field: &'static str,
    count: u32,
    capacity: usize,
) -> Result<(), ValidationError> {
    if (count as u64) <= capacity as u64 {
        Ok(())
    } else {
        Err(ValidationError::CountOverCapacity {
            field,
            count: count as u64,
            capacity: capacity as u64,
        })
    }
}
