//! A step's `info` dict (`Info`: numbers and arrays by Gymnasium's keys), the Python type of
//! each value (`InfoKind`), and the vector env's columns for them (`InfoLayout`).

/// The `info` dict of one step or reset: Gymnasium's keys in Gymnasium's order, each a number
/// or (Humanoid-v5's tendon lengths and velocities) an array of numbers. Values live in one
/// buffer that `clear` keeps, so a step allocates nothing.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Info {
    entries: Vec<Entry>,
    values: Vec<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    key: &'static str,
    start: usize,
    len: usize,
    array: bool,
}

/// One info value: a number, or an array (a numpy float64 array in Gymnasium).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InfoValue<'a> {
    Number(f64),
    Array(&'a [f64]),
}

impl<'a> InfoValue<'a> {
    /// The value's numbers: one for a number.
    pub fn values(self) -> std::borrow::Cow<'a, [f64]> {
        match self {
            InfoValue::Number(x) => std::borrow::Cow::Owned(vec![x]),
            InfoValue::Array(a) => std::borrow::Cow::Borrowed(a),
        }
    }
    /// How many numbers the value holds (1 for a number).
    pub fn width(self) -> usize {
        match self {
            InfoValue::Number(_) => 1,
            InfoValue::Array(a) => a.len(),
        }
    }
}

impl Info {
    pub fn clear(&mut self) {
        self.entries.clear();
        self.values.clear();
    }
    /// Sets `key` to a number (replacing an earlier value, as a Python dict assignment does).
    pub fn set(&mut self, key: &'static str, value: f64) {
        self.put(key, &[value], false);
    }
    /// Sets `key` to a copy of `values` (Gymnasium's `array.copy()`).
    pub fn set_array(&mut self, key: &'static str, values: &[f64]) {
        self.put(key, values, true);
    }
    fn put(&mut self, key: &'static str, values: &[f64], array: bool) {
        match self.entries.iter().position(|e| e.key == key) {
            Some(i) if self.entries[i].len == values.len() => {
                let e = &mut self.entries[i];
                e.array = array;
                self.values[e.start..e.start + e.len].copy_from_slice(values);
            }
            found => {
                let entry = Entry {
                    key,
                    start: self.values.len(),
                    len: values.len(),
                    array,
                };
                self.values.extend_from_slice(values);
                match found {
                    Some(i) => self.entries[i] = entry,
                    None => self.entries.push(entry),
                }
            }
        }
    }
    /// The number under `key` (None for an absent key or an array).
    pub fn get(&self, key: &str) -> Option<f64> {
        match self.value(key)? {
            InfoValue::Number(x) => Some(x),
            InfoValue::Array(_) => None,
        }
    }
    pub fn value(&self, key: &str) -> Option<InfoValue<'_>> {
        let e = self.entries.iter().find(|e| e.key == key)?;
        Some(self.of(e))
    }
    fn of(&self, e: &Entry) -> InfoValue<'_> {
        let v = &self.values[e.start..e.start + e.len];
        if e.array {
            InfoValue::Array(v)
        } else {
            InfoValue::Number(v[0])
        }
    }
    /// The entries in Gymnasium's order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = (&'static str, InfoValue<'_>)> + '_ {
        self.entries.iter().map(|e| (e.key, self.of(e)))
    }
    pub fn len(&self) -> usize {
        self.entries.len()
    }
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// The Python type Gymnasium's env gives an info value (found by running Gymnasium's envs with
/// float32 and float64 actions): numpy float64, the action's dtype (numpy computes
/// `ctrl_cost_weight * np.sum(np.square(action))` in it), a Python float (where Gymnasium
/// multiplies a Python bool), a Python int (InvertedPendulum-v5's `int(not terminated)`) or a
/// float64 array (Humanoid-v5's `ten_length.copy()`).
/// The same kinds name a step's reward type (`EnvFacts::reward`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InfoKind {
    F64,
    ActionDtype,
    PyFloat,
    PyInt,
    Array,
}

impl InfoKind {
    /// The name the Python faces use: "float64", "action" (the action's dtype), "float", "int"
    /// or "array".
    pub fn name(self) -> &'static str {
        match self {
            InfoKind::F64 => "float64",
            InfoKind::ActionDtype => "action",
            InfoKind::PyFloat => "float",
            InfoKind::PyInt => "int",
            InfoKind::Array => "array",
        }
    }
}

/// Where each info key's values go in a vector env's info row: reset's keys first, then step's,
/// each over as many columns as its value has numbers.
#[derive(Debug, Clone, Default)]
pub(crate) struct InfoLayout {
    pub keys: Vec<&'static str>,
    pub widths: Vec<usize>,
    offsets: Vec<usize>,
    pub columns: usize,
}

impl InfoLayout {
    /// Adds the keys of `info` not there yet.
    pub fn add(&mut self, info: &Info) {
        for (key, value) in info.iter() {
            if !self.keys.contains(&key) {
                self.keys.push(key);
                self.widths.push(value.width());
                self.offsets.push(self.columns);
                self.columns += value.width();
            }
        }
    }

    /// Writes `info` into one env's info row; absent keys hold 0 (as Gymnasium's batched infos
    /// do) with a false mask.
    pub fn write(&self, info: &Info, values: &mut [f64], mask: &mut [bool]) {
        mask.fill(false);
        values.fill(0.0);
        for (key, value) in info.iter() {
            let Some(j) = self.keys.iter().position(|k| *k == key) else {
                continue;
            };
            let cols = self.offsets[j]..self.offsets[j] + self.widths[j];
            match value {
                InfoValue::Number(x) => values[cols.start] = x,
                // Each config's arrays keep their length (the model's tendons).
                InfoValue::Array(a) => values[cols.clone()].copy_from_slice(&a[..cols.len()]),
            }
            mask[cols].fill(true);
        }
    }
}
