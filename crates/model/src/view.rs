//! Borrowed tensors that carry their dimensions (row-major: the last dimension varies fastest), the
//! length checked where one is built, so that a shape is read from the value rather than from prose.

use crate::{Error, Result};

/// `data` as a row-major tensor of dimensions `dims`.
#[derive(Debug, PartialEq)]
pub struct View<'a, T, const N: usize> {
    data: &'a [T],
    dims: [usize; N],
}

// Derived `Clone`/`Copy` would ask the same of `T`; a view is a shared borrow whatever `T` is.
impl<T, const N: usize> Clone for View<'_, T, N> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T, const N: usize> Copy for View<'_, T, N> {}

impl<'a, T, const N: usize> View<'a, T, N> {
    /// The view of `data` as `dims`; an error naming the input `name` unless `data` holds exactly
    /// the product of `dims` values.
    pub fn new(name: &str, data: &'a [T], dims: [usize; N]) -> Result<Self> {
        let want: usize = dims.iter().product();
        if data.len() != want {
            return Err(Error::input(name, format!("{} values do not make a {dims:?} tensor", data.len())));
        }
        Ok(Self { data, dims })
    }

    /// The view of `data` as `dims` from an array's shape (a `.npz` member's); an error naming `name`
    /// unless the shape has `N` dimensions and fits `data`.
    pub fn from_shape(name: &str, data: &'a [T], shape: &[usize]) -> Result<Self> {
        let dims = <[usize; N]>::try_from(shape)
            .map_err(|_| Error::input(name, format!("shape {shape:?}, expected {N} dimensions")))?;
        Self::new(name, data, dims)
    }

    pub fn data(&self) -> &'a [T] {
        self.data
    }

    pub fn dims(&self) -> [usize; N] {
        self.dims
    }

    /// Item `i` of the first dimension, as a view whose first dimension is 1.
    ///
    /// # Panics
    /// When `i` is not below the first dimension.
    pub fn item(&self, i: usize) -> Self {
        assert!(i < self.dims[0], "item {i} of {:?}", self.dims);
        let n = self.data.len() / self.dims[0];
        let mut dims = self.dims;
        dims[0] = 1;
        Self { data: &self.data[i * n..(i + 1) * n], dims }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_are_checked_and_items_keep_their_shape() {
        let data: Vec<f32> = (0..24).map(|v| v as f32).collect();
        let v = View::new("x", &data, [2, 3, 1, 4]).unwrap();
        let second = v.item(1);
        assert_eq!((second.dims(), second.data()[0]), ([1, 3, 1, 4], 12.0));
        let err = View::new("x", &data[..23], [2, 3, 1, 4]).unwrap_err().to_string();
        assert_eq!(err, "input 'x': 23 values do not make a [2, 3, 1, 4] tensor");
        assert!(View::<f32, 2>::from_shape("style", &data, &[2, 3, 4]).is_err());
        assert_eq!(View::<f32, 2>::from_shape("style", &data, &[4, 6]).unwrap().dims(), [4, 6]);
    }
}
