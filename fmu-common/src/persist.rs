//! A model's part of an FMU state, declared once: [`Persist`] writes a value with the layer's
//! codec ([`Writer`]) and reads it back ([`Reader`]), and [`persist!`](crate::persist)
//! implements it for a struct from one list of its fields. Save and load come from the same
//! list, so they cannot fall out of order, and the load is a struct literal, so a field left
//! out of the list does not compile.
//!
//! The bytes: `bool` one byte (0 or 1, anything else reads as true), `u32`/`u64`/`f64`
//! little-endian, arrays and nalgebra matrices their elements (matrices column-major),
//! `Option` a flag byte and, when `Some`, the value, a struct its fields in the listed order.

pub use fmi_export::{Reader, Writer};
use nalgebra::SMatrix;

/// A value an FMU state holds.
pub trait Persist: Sized {
    fn save(&self, w: &mut Writer);
    fn load(r: &mut Reader) -> Result<Self, String>;
}

impl Persist for bool {
    fn save(&self, w: &mut Writer) {
        w.u8(*self as u8);
    }
    fn load(r: &mut Reader) -> Result<Self, String> {
        Ok(r.u8()? != 0)
    }
}

impl Persist for f64 {
    fn save(&self, w: &mut Writer) {
        w.f64(*self);
    }
    fn load(r: &mut Reader) -> Result<Self, String> {
        r.f64()
    }
}

impl Persist for u32 {
    fn save(&self, w: &mut Writer) {
        w.u32(*self);
    }
    fn load(r: &mut Reader) -> Result<Self, String> {
        r.u32()
    }
}

impl Persist for u64 {
    fn save(&self, w: &mut Writer) {
        w.u64(*self);
    }
    fn load(r: &mut Reader) -> Result<Self, String> {
        r.u64()
    }
}

impl<T: Persist + Copy + Default, const N: usize> Persist for [T; N] {
    fn save(&self, w: &mut Writer) {
        for x in self {
            x.save(w);
        }
    }
    fn load(r: &mut Reader) -> Result<Self, String> {
        let mut a = [T::default(); N];
        for x in &mut a {
            *x = T::load(r)?;
        }
        Ok(a)
    }
}

impl<const R: usize, const C: usize> Persist for SMatrix<f64, R, C> {
    fn save(&self, w: &mut Writer) {
        w.f64s(self.as_slice());
    }
    fn load(r: &mut Reader) -> Result<Self, String> {
        let mut m = Self::zeros();
        r.f64s(m.as_mut_slice())?;
        Ok(m)
    }
}

impl<T: Persist> Persist for Option<T> {
    fn save(&self, w: &mut Writer) {
        self.is_some().save(w);
        if let Some(x) = self {
            x.save(w);
        }
    }
    fn load(r: &mut Reader) -> Result<Self, String> {
        Ok(if bool::load(r)? { Some(T::load(r)?) } else { None })
    }
}

/// Implements [`Persist`] for a struct from the list of its fields, in the order of the
/// bytes: `persist!(Commands { thrust, torque, tau });`, with generics in braces first:
/// `persist!({const N: usize} Thing<N> { a, b });`.
#[macro_export]
macro_rules! persist {
    ($({$($g:tt)*})? $ty:ty { $($field:ident),+ $(,)? }) => {
        impl<$($($g)*)?> $crate::persist::Persist for $ty {
            fn save(&self, w: &mut $crate::persist::Writer) {
                $($crate::persist::Persist::save(&self.$field, w);)+
            }
            fn load(r: &mut $crate::persist::Reader) -> Result<Self, String> {
                // (a struct literal evaluates its fields in the order written)
                Ok(Self { $($field: $crate::persist::Persist::load(r)?),+ })
            }
        }
    };
}

persist!({const N: usize, const NV: usize} dynamics::State<N, NV> { p, r, q, v });
persist!(crate::Commands { thrust, torque, tau });

#[cfg(test)]
mod tests {
    use super::Persist;
    use fmi_export::{Reader, Writer};

    #[test]
    fn a_struct_round_trips_in_its_listed_order() {
        let x = dynamics::AerialManipulatorState::zero();
        let c = crate::Commands { thrust: 1.0, torque: [2.0, 3.0, 4.0].into(), tau: nalgebra::SVector::from_fn(|k, _| k as f64) };
        let mut w = Writer::default();
        Some(x).save(&mut w);
        None::<f64>.save(&mut w);
        c.save(&mut w);
        assert_eq!(w.buf.len(), 1 + 8 * (3 + 9 + 7 + 13) + 1 + 8 * 11);
        let mut r = Reader::new(&w.buf);
        assert_eq!(Option::<dynamics::AerialManipulatorState>::load(&mut r).unwrap(), Some(x));
        assert_eq!(Option::<f64>::load(&mut r).unwrap(), None);
        assert_eq!(crate::Commands::load(&mut r).unwrap(), c);
        r.finish().unwrap();
        // the thrust first, then the torques and joint torques
        assert_eq!(&w.buf[w.buf.len() - 88..w.buf.len() - 80], &1.0f64.to_le_bytes());
    }
}
