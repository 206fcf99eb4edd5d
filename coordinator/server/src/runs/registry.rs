//! What the coordinator keeps by id and lists in creation order: its runs and its studies,
//! listed whole or a page at a time, and removed when deleted.
//!
//! Each item has a place, a number that only grows: paging on from an id lists the items after
//! its place. A removed item's place is remembered (a few bytes per deleted id, until the
//! coordinator restarts), so that a page token naming a run deleted meanwhile still pages on
//! from where that run was listed.

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex};

/// Items by id, listed in the order they were inserted.
pub struct Registry<T> {
    items: Mutex<Items<T>>,
}

struct Items<T> {
    /// Each listed id's place in `order`.
    places: HashMap<String, u64>,
    /// The places of ids that were listed and removed.
    removed: HashMap<String, u64>,
    order: BTreeMap<u64, (String, Arc<T>)>,
    next_place: u64,
}

/// A page of items, and the id of its last one if more follow it.
pub struct Page<T> {
    pub items: Vec<Arc<T>>,
    pub more_after: Option<String>,
}

impl<T> Default for Registry<T> {
    fn default() -> Self {
        Registry {
            items: Mutex::new(Items {
                places: HashMap::new(),
                removed: HashMap::new(),
                order: BTreeMap::new(),
                next_place: 0,
            }),
        }
    }
}

impl<T> Registry<T> {
    fn lock(&self) -> std::sync::MutexGuard<'_, Items<T>> {
        self.items.lock().expect("registry")
    }

    /// Adds `item` at the end, or replaces the item of that id where it is listed.
    pub fn insert(&self, id: &str, item: Arc<T>) {
        let mut items = self.lock();
        match items.places.get(id) {
            Some(&place) => {
                items.order.insert(place, (id.to_string(), item));
            }
            None => {
                let place = items.next_place;
                items.next_place += 1;
                items.removed.remove(id);
                items.places.insert(id.to_string(), place);
                items.order.insert(place, (id.to_string(), item));
            }
        }
    }

    pub fn get(&self, id: &str) -> Option<Arc<T>> {
        let items = self.lock();
        let place = items.places.get(id)?;
        Some(items.order[place].1.clone())
    }

    /// Takes the item of `id` off the list; returns it, or None if it was not listed.
    pub fn remove(&self, id: &str) -> Option<Arc<T>> {
        let mut items = self.lock();
        let place = items.places.remove(id)?;
        items.removed.insert(id.to_string(), place);
        items.order.remove(&place).map(|(_, item)| item)
    }

    pub fn list(&self) -> Vec<Arc<T>> {
        self.lock()
            .order
            .values()
            .map(|(_, item)| item.clone())
            .collect()
    }

    /// At most `size` items, from the one after `after` (from the first if None); None if
    /// `after` is not an id listed here (or removed since this coordinator started). Items are
    /// only ever added at the end, so paging on from each page's last id lists every item
    /// still listed exactly once, however many are added or removed meanwhile.
    pub fn page(&self, after: Option<&str>, size: usize) -> Option<Page<T>> {
        let items = self.lock();
        let start = match after {
            Some(id) => *items.places.get(id).or_else(|| items.removed.get(id))? + 1,
            None => 0,
        };
        let mut following = items.order.range(start..);
        let page: Vec<&(String, Arc<T>)> = following.by_ref().take(size).map(|(_, e)| e).collect();
        let more_after = following
            .next()
            .and_then(|_| page.last().map(|(id, _)| id.clone()));
        Some(Page {
            items: page.iter().map(|(_, item)| item.clone()).collect(),
            more_after,
        })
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

    #[test]
    fn pages_list_every_item_once_also_those_added_between_pages() {
        let registry = Registry::default();
        for i in 0..5 {
            registry.insert(&i.to_string(), Arc::new(i));
        }
        let values = |page: &Page<i32>| page.items.iter().map(|v| **v).collect::<Vec<_>>();
        let first = registry.page(None, 2).unwrap();
        assert_eq!(values(&first), [0, 1]);
        assert_eq!(first.more_after.as_deref(), Some("1"));
        registry.insert("5", Arc::new(5));
        let second = registry.page(first.more_after.as_deref(), 3).unwrap();
        assert_eq!(values(&second), [2, 3, 4]);
        let last = registry.page(second.more_after.as_deref(), 3).unwrap();
        assert_eq!(values(&last), [5]);
        assert!(last.more_after.is_none());
        // A page that ends exactly at the last item says nothing follows.
        assert!(registry.page(Some("3"), 2).unwrap().more_after.is_none());
        assert!(registry.page(Some("nope"), 2).is_none());
        assert!(registry.page(None, 0).unwrap().items.is_empty());
    }

    #[test]
    fn a_removed_item_is_gone_and_a_token_naming_it_still_pages_on() {
        let registry = Registry::default();
        for i in 0..4 {
            registry.insert(&i.to_string(), Arc::new(i));
        }
        let values = |page: &Page<i32>| page.items.iter().map(|v| **v).collect::<Vec<_>>();
        let first = registry.page(None, 2).unwrap();
        assert_eq!(first.more_after.as_deref(), Some("1"));
        assert_eq!(registry.remove("1").as_deref(), Some(&1));
        assert!(registry.remove("1").is_none());
        assert!(registry.get("1").is_none());
        let listed: Vec<i32> = registry.list().iter().map(|v| **v).collect();
        assert_eq!(listed, [0, 2, 3]);
        let second = registry.page(first.more_after.as_deref(), 2).unwrap();
        assert_eq!(values(&second), [2, 3]);
        assert!(second.more_after.is_none());
        // Listed again under the removed id, it goes at the end.
        registry.insert("1", Arc::new(10));
        let listed: Vec<i32> = registry.list().iter().map(|v| **v).collect();
        assert_eq!(listed, [0, 2, 3, 10]);
    }
}
