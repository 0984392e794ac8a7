//! Variable values, indexed by value reference, and the byte codec used for FMU states.

use model_description::{Start, Table, Vr};
use std::ops::{Deref, DerefMut, Index, IndexMut};

/// The values of one type, indexed by value reference: `v.real[r.k_r]` (a slice otherwise:
/// `len`, `iter`).
#[derive(Clone, Debug, PartialEq)]
pub struct ByVr<T>(pub Vec<T>);

impl<T> Index<Vr> for ByVr<T> {
    type Output = T;
    #[inline]
    fn index(&self, vr: Vr) -> &T {
        &self.0[vr as usize]
    }
}

impl<T> IndexMut<Vr> for ByVr<T> {
    #[inline]
    fn index_mut(&mut self, vr: Vr) -> &mut T {
        &mut self.0[vr as usize]
    }
}

impl<T> Deref for ByVr<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.0
    }
}

impl<T> DerefMut for ByVr<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        &mut self.0
    }
}

/// The current value of every variable, indexed by value reference (one dense array per
/// type; entries of other types are unused).
#[derive(Clone, Debug, PartialEq)]
pub struct Values {
    pub real: ByVr<f64>,
    pub integer: ByVr<i32>,
    pub boolean: ByVr<bool>,
    pub string: ByVr<String>,
}

impl Values {
    /// Start values of the table (0 / false / "" where there is none).
    pub fn from_table(t: &Table) -> Self {
        let n = t.vars.len();
        let mut v = Values {
            real: ByVr(vec![0.0; n]),
            integer: ByVr(vec![0; n]),
            boolean: ByVr(vec![false; n]),
            string: ByVr(vec![String::new(); n]),
        };
        for var in &t.vars {
            let i = var.vr;
            match &var.start {
                Start::Real(x) => v.real[i] = *x,
                Start::Integer(x) => v.integer[i] = *x,
                Start::Boolean(x) => v.boolean[i] = *x,
                Start::String(x) => v.string[i] = x.clone(),
                Start::None => {}
            }
        }
        v
    }

    /// `n` consecutive reals starting at `vr`.
    #[inline]
    pub fn reals(&self, vr: Vr, n: usize) -> &[f64] {
        &self.real.0[vr as usize..vr as usize + n]
    }

    #[inline]
    pub fn reals_mut(&mut self, vr: Vr, n: usize) -> &mut [f64] {
        &mut self.real.0[vr as usize..vr as usize + n]
    }

    /// `K` consecutive reals starting at `vr`, as an array.
    #[inline]
    pub fn array<const K: usize>(&self, vr: Vr) -> [f64; K] {
        self.reals(vr, K).try_into().unwrap()
    }

    /// Writes consecutive reals starting at `vr`.
    #[inline]
    pub fn set_reals(&mut self, vr: Vr, xs: &[f64]) {
        self.reals_mut(vr, xs.len()).copy_from_slice(xs);
    }

    /// The parameter entries only (everything else zeroed): two models built from equal
    /// keys are equal.
    pub fn parameters_only(&self, t: &Table) -> Values {
        let mut k = self.clone();
        for var in &t.vars {
            if var.causality != model_description::Causality::Parameter {
                let i = var.vr;
                (k.real[i], k.integer[i], k.boolean[i]) = (0.0, 0, false);
                k.string[i].clear();
            }
        }
        k
    }

    pub(crate) fn save(&self, w: &mut Writer) {
        w.u32(self.real.len() as u32);
        for x in self.real.iter() {
            w.f64(*x);
        }
        for x in self.integer.iter() {
            w.i32(*x);
        }
        for x in self.boolean.iter() {
            w.u8(*x as u8);
        }
        for s in self.string.iter() {
            w.str(s);
        }
    }

    pub(crate) fn load(&mut self, r: &mut Reader) -> Result<(), String> {
        let n = r.u32()? as usize;
        if n != self.real.len() {
            return Err(format!("FMU state holds {n} variables, this FMU has {}", self.real.len()));
        }
        for x in self.real.iter_mut() {
            *x = r.f64()?;
        }
        for x in self.integer.iter_mut() {
            *x = r.i32()?;
        }
        for x in self.boolean.iter_mut() {
            *x = r.u8()? != 0;
        }
        for s in self.string.iter_mut() {
            *s = r.str()?;
        }
        Ok(())
    }
}

/// Little-endian byte writer for FMU states.
#[derive(Default, Debug)]
pub struct Writer {
    pub buf: Vec<u8>,
}

impl Writer {
    pub fn u8(&mut self, x: u8) {
        self.buf.push(x);
    }
    pub fn u32(&mut self, x: u32) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    pub fn u64(&mut self, x: u64) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    pub fn i32(&mut self, x: i32) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    pub fn f64(&mut self, x: f64) {
        self.buf.extend_from_slice(&x.to_bits().to_le_bytes());
    }
    pub fn f64s(&mut self, xs: &[f64]) {
        for x in xs {
            self.f64(*x);
        }
    }
    pub fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.buf.extend_from_slice(b);
    }
    pub fn str(&mut self, s: &str) {
        self.bytes(s.as_bytes());
    }
}

/// Reader matching [`Writer`]; every read checks the remaining length.
#[derive(Debug)]
pub struct Reader<'a> {
    pub buf: &'a [u8],
}

impl<'a> Reader<'a> {
    pub fn new(buf: &'a [u8]) -> Self {
        Reader { buf }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.buf.len() < n {
            return Err("FMU state is truncated".into());
        }
        let (a, b) = self.buf.split_at(n);
        self.buf = b;
        Ok(a)
    }
    pub fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    pub fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    pub fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    pub fn i32(&mut self) -> Result<i32, String> {
        Ok(i32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    pub fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }
    pub fn f64s(&mut self, out: &mut [f64]) -> Result<(), String> {
        for x in out.iter_mut() {
            *x = self.f64()?;
        }
        Ok(())
    }
    pub fn bytes(&mut self) -> Result<&'a [u8], String> {
        let n = self.u64()? as usize;
        self.take(n)
    }
    pub fn str(&mut self) -> Result<String, String> {
        String::from_utf8(self.bytes()?.to_vec()).map_err(|_| "FMU state holds invalid UTF-8".to_string())
    }
    pub fn finish(&self) -> Result<(), String> {
        if self.buf.is_empty() {
            Ok(())
        } else {
            Err(format!("FMU state has {} trailing bytes", self.buf.len()))
        }
    }
}
