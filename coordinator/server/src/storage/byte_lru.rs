//! A cache bounded by bytes: values by key, each with its size, the least recently used
//! evicted first once the sizes add up past the cap. A value larger than the whole cap is not
//! kept at all. The coordinator holds robot bundles in one ([`crate::storage::bundles`]).

use std::collections::{BTreeMap, HashMap};

pub struct ByteLru<V> {
    cap: usize,
    used: usize,
    /// Each key's value, size and last use.
    entries: HashMap<String, Entry<V>>,
    /// Keys by last use, the oldest first.
    uses: BTreeMap<u64, String>,
    clock: u64,
}

struct Entry<V> {
    value: V,
    bytes: usize,
    used_at: u64,
}

impl<V: Clone> ByteLru<V> {
    /// An empty cache of at most `cap` bytes.
    pub fn new(cap: usize) -> ByteLru<V> {
        ByteLru {
            cap,
            used: 0,
            entries: HashMap::new(),
            uses: BTreeMap::new(),
            clock: 0,
        }
    }

    /// The value of `key`, now the most recently used.
    pub fn get(&mut self, key: &str) -> Option<V> {
        self.clock += 1;
        let entry = self.entries.get_mut(key)?;
        self.uses.remove(&entry.used_at);
        entry.used_at = self.clock;
        self.uses.insert(self.clock, key.to_string());
        Some(entry.value.clone())
    }

    /// Keeps `value` of `bytes` under `key` as the most recently used, evicting the least
    /// recently used values until it fits; returns the keys evicted. Not kept if larger than
    /// the cap.
    pub fn insert(&mut self, key: &str, value: V, bytes: usize) -> Vec<String> {
        self.remove(key);
        if bytes > self.cap {
            return Vec::new();
        }
        let mut evicted = Vec::new();
        while self.used + bytes > self.cap {
            let Some((_, oldest)) = self.uses.pop_first() else {
                break;
            };
            if let Some(entry) = self.entries.remove(&oldest) {
                self.used -= entry.bytes;
            }
            evicted.push(oldest);
        }
        self.clock += 1;
        self.used += bytes;
        self.uses.insert(self.clock, key.to_string());
        self.entries.insert(
            key.to_string(),
            Entry {
                value,
                bytes,
                used_at: self.clock,
            },
        );
        evicted
    }

    /// Drops the value of `key`, if held.
    pub fn remove(&mut self, key: &str) {
        if let Some(entry) = self.entries.remove(key) {
            self.uses.remove(&entry.used_at);
            self.used -= entry.bytes;
        }
    }

    /// The bytes the values held add up to: at most the cap.
    pub fn used(&self) -> usize {
        self.used
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_least_recently_used_go_first_and_the_sizes_stay_under_the_cap() {
        let mut cache = ByteLru::new(10);
        assert!(cache.insert("a", 1, 4).is_empty());
        assert!(cache.insert("b", 2, 4).is_empty());
        // `a` used again, so `b` is the oldest when `c` needs room.
        assert_eq!(cache.get("a"), Some(1));
        assert_eq!(cache.insert("c", 3, 4), ["b"]);
        assert_eq!(cache.used(), 8);
        assert_eq!(cache.get("b"), None);
        // Making room for a large value may evict several.
        assert_eq!(cache.insert("d", 4, 9), ["a", "c"]);
        assert_eq!(cache.used(), 9);
        // Replacing a key counts its new size only.
        assert!(cache.insert("d", 5, 10).is_empty());
        assert_eq!((cache.get("d"), cache.used()), (Some(5), 10));
        // Larger than the cap: not kept, and nothing evicted for it.
        assert!(cache.insert("e", 6, 11).is_empty());
        assert_eq!((cache.get("e"), cache.get("d")), (None, Some(5)));
        let mut none = ByteLru::new(0);
        none.insert("a", 1, 1);
        assert_eq!((none.get("a"), none.used()), (None, 0));
    }
}
