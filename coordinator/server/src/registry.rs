//! What the coordinator keeps by id and lists in creation order: its runs and its studies.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Items by id, listed in the order they were inserted.
pub struct Registry<T> {
    items: Mutex<Items<T>>,
}

struct Items<T> {
    by_id: HashMap<String, Arc<T>>,
    order: Vec<String>,
}

impl<T> Default for Registry<T> {
    fn default() -> Self {
        Registry {
            items: Mutex::new(Items {
                by_id: HashMap::new(),
                order: Vec::new(),
            }),
        }
    }
}

impl<T> Registry<T> {
    pub fn insert(&self, id: &str, item: Arc<T>) {
        let mut items = self.items.lock().expect("registry");
        if items.by_id.insert(id.to_string(), item).is_none() {
            items.order.push(id.to_string());
        }
    }

    pub fn get(&self, id: &str) -> Option<Arc<T>> {
        self.items.lock().expect("registry").by_id.get(id).cloned()
    }

    pub fn list(&self) -> Vec<Arc<T>> {
        let items = self.items.lock().expect("registry");
        items
            .order
            .iter()
            .filter_map(|id| items.by_id.get(id).cloned())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn items_list_in_insertion_order_and_an_id_is_listed_once() {
        let registry = Registry::default();
        for (id, value) in [("b", 1), ("a", 2), ("b", 3)] {
            registry.insert(id, Arc::new(value));
        }
        let listed: Vec<i32> = registry.list().iter().map(|v| **v).collect();
        assert_eq!(listed, [3, 2]);
        assert_eq!(registry.get("a").as_deref(), Some(&2));
        assert!(registry.get("c").is_none());
    }
}
