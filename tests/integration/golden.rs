//! What the golden-file tests share: reading a file of tests/golden/, its arrays as f32, and
//! a reference's recorded draws as the noise of an update.
use std::collections::{BTreeMap, VecDeque};

use mjil_bindings::python::NdArray;

/// The arrays of tests/golden/`name` by name.
pub fn load(name: &str) -> BTreeMap<String, NdArray> {
    let path = crate::common::root().join("tests/golden").join(name);
    mjil_bindings::python::load_npz(&path)
        .unwrap()
        .into_iter()
        .collect()
}

pub fn f32s(a: &NdArray) -> Vec<f32> {
    a.data.iter().map(|&x| x as f32).collect()
}

/// The golden draws in the order the update asks for them.
pub struct Recorded(pub VecDeque<Vec<f32>>);

impl mjil::rl::update::Noise for Recorded {
    fn normals(&mut self, n: usize, out: &mut Vec<f32>) {
        let next = self.0.pop_front().expect("a recorded draw");
        assert_eq!(next.len(), n, "draw size");
        *out = next;
    }
}
