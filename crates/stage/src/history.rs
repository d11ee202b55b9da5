//! Undo and redo: a bounded stack of states before each edit (one step per drag, click or
//! preset), and the states undone since the last edit.

/// Undo/redo stacks of states of type `T`.
#[derive(Debug, Clone)]
pub struct History<T> {
    undo: Vec<T>,
    redo: Vec<T>,
    limit: usize,
}

/// Undo steps kept by default.
pub const DEFAULT_UNDO_LIMIT: usize = 200;

impl<T> Default for History<T> {
    fn default() -> Self {
        History::new(DEFAULT_UNDO_LIMIT)
    }
}

impl<T> History<T> {
    /// Empty stacks keeping at most `limit` undo steps (at least one).
    pub fn new(limit: usize) -> History<T> {
        History {
            undo: Vec::new(),
            redo: Vec::new(),
            limit: limit.max(1),
        }
    }

    /// Records `before`, the state before an edit: it becomes the next undo step, and the
    /// redo steps are dropped (a new edit starts a new branch).
    pub fn record(&mut self, before: T) {
        if self.undo.len() == self.limit {
            self.undo.remove(0);
        }
        self.undo.push(before);
        self.redo.clear();
    }

    /// Undoes one step: returns the state to go back to, and keeps `current` for redo.
    pub fn undo(&mut self, current: T) -> Option<T> {
        let back = self.undo.pop()?;
        self.redo.push(current);
        Some(back)
    }

    /// Redoes one undone step: returns the state to go to, and keeps `current` for undo.
    pub fn redo(&mut self, current: T) -> Option<T> {
        let next = self.redo.pop()?;
        self.undo.push(current);
        Some(next)
    }

    /// Whether a step can be undone.
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// Whether an undone step can be redone.
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// Undo steps available.
    pub fn undo_len(&self) -> usize {
        self.undo.len()
    }

    /// Forgets every step (e.g. after a new body or scene).
    pub fn clear(&mut self) {
        self.undo.clear();
        self.redo.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undo_and_redo_walk_back_and_forth() {
        let mut h = History::new(10);
        let mut state = 0;
        for next in 1..=3 {
            h.record(state);
            state = next;
        }
        assert_eq!(h.undo_len(), 3);
        state = h.undo(state).expect("undo");
        assert_eq!(state, 2);
        state = h.undo(state).expect("undo");
        assert_eq!(state, 1);
        state = h.redo(state).expect("redo");
        assert_eq!(state, 2);
        // A new edit drops the redo branch.
        h.record(state);
        state = 9;
        assert!(!h.can_redo());
        assert_eq!(h.undo(state), Some(2));
        assert_eq!(h.undo(2), Some(1));
        assert_eq!(h.undo(1), Some(0));
        assert_eq!(h.undo(0), None);
    }

    #[test]
    fn the_oldest_steps_fall_off_at_the_limit() {
        let mut h = History::new(2);
        h.record(1);
        h.record(2);
        h.record(3);
        assert_eq!(h.undo_len(), 2);
        assert_eq!(h.undo(4), Some(3));
        assert_eq!(h.undo(3), Some(2));
        assert_eq!(h.undo(2), None);
    }
}
