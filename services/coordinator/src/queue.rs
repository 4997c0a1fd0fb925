//! The legs waiting for a worker, taken in turn across clients and, within a client, across
//! its missions: a mission's legs keep their order, each client with legs waiting gets the
//! next worker in round-robin, and in its turn so does each of its missions. A small mission
//! is not stuck behind every leg of a large one submitted before it, and a client with many
//! missions gets no more workers than a client with one.

use std::collections::{HashMap, VecDeque};
use std::hash::Hash;

/// Round-robin over keys, each with items that keep their order.
#[derive(Debug)]
struct Turns<K, V> {
    /// Keys with items waiting, in turn order.
    order: VecDeque<K>,
    items: HashMap<K, VecDeque<V>>,
}

impl<K, V> Default for Turns<K, V> {
    fn default() -> Self {
        Turns {
            order: VecDeque::new(),
            items: HashMap::new(),
        }
    }
}

impl<K: Clone + Eq + Hash, V> Turns<K, V> {
    /// Adds an item last for its key; `first`: first for its key, and the key first in turn.
    fn push(&mut self, k: &K, v: V, first: bool) {
        let q = self.items.entry(k.clone()).or_default();
        let was_idle = q.is_empty();
        if first {
            q.push_front(v);
            if let Some(p) = self.order.iter().position(|o| o == k) {
                self.order.remove(p);
            }
            self.order.push_front(k.clone());
        } else {
            q.push_back(v);
            if was_idle {
                self.order.push_back(k.clone());
            }
        }
    }

    /// The first item of the key whose turn it is; the key then goes last if it has more.
    fn pop(&mut self) -> Option<(K, V)> {
        let k = self.order.pop_front()?;
        let q = self.items.get_mut(&k).expect("a key in turn has items");
        let v = q.pop_front().expect("a key in turn has items");
        if q.is_empty() {
            self.items.remove(&k);
        } else {
            self.order.push_back(k.clone());
        }
        Some((k, v))
    }
}

/// Clients in turn, each with its missions in turn, each with its legs in order.
#[derive(Debug, Default)]
pub struct LegQueue {
    /// Clients with legs waiting, in turn order (each once).
    clients: VecDeque<String>,
    missions: HashMap<String, Turns<String, u32>>,
    len: usize,
}

impl LegQueue {
    fn push(&mut self, client: &str, id: &str, leg: u32, first: bool) {
        let ms = self.missions.entry(client.to_string()).or_default();
        let was_idle = ms.order.is_empty();
        ms.push(&id.to_string(), leg, first);
        if first {
            self.clients.retain(|c| c != client);
            self.clients.push_front(client.to_string());
        } else if was_idle {
            self.clients.push_back(client.to_string());
        }
        self.len += 1;
    }

    /// Adds a leg at the end of its mission's legs.
    pub fn push_back(&mut self, client: &str, id: &str, leg: u32) {
        self.push(client, id, leg, false)
    }

    /// Puts a leg back first in its mission's legs, its mission first in its client's turn
    /// and its client first in turn: a leg that came back from a failed worker goes out
    /// again at once.
    pub fn push_front(&mut self, client: &str, id: &str, leg: u32) {
        self.push(client, id, leg, true)
    }

    /// The next leg (mission id, leg).
    pub fn pop(&mut self) -> Option<(String, u32)> {
        let client = self.clients.pop_front()?;
        let ms = self
            .missions
            .get_mut(&client)
            .expect("a client in turn has missions");
        let (id, leg) = ms.pop().expect("a client in turn has legs");
        if ms.order.is_empty() {
            self.missions.remove(&client);
        } else {
            self.clients.push_back(client);
        }
        self.len -= 1;
        Some((id, leg))
    }

    /// Legs waiting in all.
    pub fn len(&self) -> usize {
        self.len
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drain(q: &mut LegQueue) -> Vec<String> {
        std::iter::from_fn(|| q.pop())
            .map(|(m, l)| format!("{m}{l}"))
            .collect()
    }

    #[test]
    fn missions_take_turns_and_keep_their_order() {
        let mut q = LegQueue::default();
        for leg in 0..5 {
            q.push_back("c", "big", leg);
        }
        q.push_back("c", "small", 0);
        q.push_back("c", "small", 1);
        assert_eq!(q.len(), 7);
        assert_eq!(
            drain(&mut q),
            ["big0", "small0", "big1", "small1", "big2", "big3", "big4"]
        );
        assert_eq!(q.len(), 0);
    }

    #[test]
    fn clients_take_turns_whatever_their_number_of_missions() {
        let mut q = LegQueue::default();
        // Ann submits three missions of two legs, then Bob one of three.
        for m in ["a1", "a2", "a3"] {
            for leg in 0..2 {
                q.push_back("ann", m, leg);
            }
        }
        for leg in 0..3 {
            q.push_back("bob", "b1", leg);
        }
        assert_eq!(
            drain(&mut q),
            [
                "a10", "b10", "a20", "b11", "a30", "b12", "a11", "a21", "a31"
            ]
        );
    }

    #[test]
    fn a_returned_leg_goes_out_first() {
        let mut q = LegQueue::default();
        q.push_back("c", "a", 0);
        q.push_back("c", "a", 1);
        q.push_back("c", "b", 0);
        q.push_back("d", "x", 0);
        assert_eq!(q.pop().unwrap(), ("a".to_string(), 0));
        q.push_front("c", "a", 0);
        assert_eq!(q.len(), 4);
        // Client c and its mission a come first again, though both had legs waiting.
        assert_eq!(drain(&mut q), ["a0", "x0", "b0", "a1"]);
        // A client with nothing waiting comes first when a leg of it is returned.
        q.push_back("c", "m", 0);
        q.push_front("e", "n", 3);
        assert_eq!(q.pop().unwrap(), ("n".to_string(), 3));
        assert_eq!(q.len(), 1);
    }
}
