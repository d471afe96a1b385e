//! The emulated scene: a UR10 as CoppeliaSim models it (`/UR10`, six `joint`/`link` pairs,
//! `connection`), and `sim.getObject`'s path rules (docs/protocols.md, CoppeliaSim §9.2).

/// What an object is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A shape (the base, a link).
    Shape,
    /// Revolute joint number 0..6 of the arm.
    Joint(usize),
    /// The attach point at the flange.
    Tip,
}

/// One scene object.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// Its handle.
    pub handle: i64,
    /// Its alias.
    pub alias: String,
    /// What it is.
    pub kind: Kind,
    parent: Option<usize>,
}

/// Which UR10 the scene holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum SceneKind {
    /// CoppeliaSim ≥ 4.3: `/UR10/joint/link/joint/…/connection`.
    #[default]
    Ur10,
    /// A scene saved by V-REP or CoppeliaSim ≤ 4.2: `UR10_joint1` … `UR10_joint6`.
    Ur10Legacy,
    /// No robot at all.
    Empty,
}

/// The scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    objects: Vec<Object>,
}

/// One path segment: an alias (with `*` wildcards), an optional sibling index `[n]` and an
/// optional match index `{n}`.
#[derive(Debug, Clone, PartialEq)]
struct Segment {
    alias: String,
    sibling: Option<usize>,
    nth: Option<usize>,
}

fn parse_segment(text: &str) -> Option<Segment> {
    let (rest, nth) = match text.strip_suffix('}').and_then(|t| t.rsplit_once('{')) {
        Some((rest, n)) => (rest, Some(n.parse().ok()?)),
        None => (text, None),
    };
    let (alias, sibling) = match rest.strip_suffix(']').and_then(|t| t.rsplit_once('[')) {
        Some((alias, n)) => (alias, Some(n.parse().ok()?)),
        None => (rest, None),
    };
    (!alias.is_empty()).then(|| Segment { alias: alias.to_owned(), sibling, nth })
}

/// `*` matches any run of characters.
fn glob(pattern: &str, text: &str) -> bool {
    match pattern.split_once('*') {
        None => pattern == text,
        Some((head, tail)) => {
            let Some(rest) = text.strip_prefix(head) else { return false };
            (0..=rest.len()).filter(|i| rest.is_char_boundary(*i)).any(|i| glob(tail, &rest[i..]))
        }
    }
}

impl Scene {
    /// A scene of the given kind; handles count from 16 as CoppeliaSim's do for a loaded model.
    pub fn new(kind: SceneKind) -> Self {
        let mut scene = Self { objects: Vec::new() };
        match kind {
            SceneKind::Empty => {}
            SceneKind::Ur10 => {
                let mut parent = scene.add("UR10", Kind::Shape, None);
                for i in 0..6 {
                    let joint = scene.add("joint", Kind::Joint(i), Some(parent));
                    parent = scene.add("link", Kind::Shape, Some(joint));
                }
                scene.add("connection", Kind::Tip, Some(parent));
            }
            SceneKind::Ur10Legacy => {
                let mut parent = scene.add("UR10", Kind::Shape, None);
                for i in 0..6 {
                    let joint = scene.add(&format!("UR10_joint{}", i + 1), Kind::Joint(i), Some(parent));
                    parent = scene.add(&format!("UR10_link{}", i + 2), Kind::Shape, Some(joint));
                }
                scene.add("UR10_connection", Kind::Tip, Some(parent));
            }
        }
        scene
    }

    fn add(&mut self, alias: &str, kind: Kind, parent: Option<usize>) -> usize {
        let handle = 16 + self.objects.len() as i64;
        self.objects.push(Object { handle, alias: alias.to_owned(), kind, parent });
        self.objects.len() - 1
    }

    /// The object of a handle.
    pub fn object(&self, handle: i64) -> Option<&Object> {
        self.objects.iter().find(|o| o.handle == handle)
    }

    /// The handle of joint `i` (0..6), if the scene has an arm.
    pub fn joint(&self, i: usize) -> Option<i64> {
        self.objects.iter().find(|o| o.kind == Kind::Joint(i)).map(|o| o.handle)
    }

    fn children(&self, parent: Option<usize>) -> impl Iterator<Item = usize> + '_ {
        (0..self.objects.len()).filter(move |i| self.objects[*i].parent == parent)
    }

    fn matches_segment(&self, index: usize, segment: &Segment) -> bool {
        let object = &self.objects[index];
        if !glob(&segment.alias, &object.alias) {
            return false;
        }
        match segment.sibling {
            None => true,
            Some(n) => {
                let siblings: Vec<usize> = self
                    .children(object.parent)
                    .filter(|s| glob(&segment.alias, &self.objects[*s].alias))
                    .collect();
                siblings.get(n) == Some(&index)
            }
        }
    }

    /// Every match of `segments` below `base` in CoppeliaSim's search order: the direct
    /// children first, then the same search inside each child.
    fn search(&self, base: Option<usize>, segments: &[Segment], out: &mut Vec<usize>) {
        let Some((first, rest)) = segments.split_first() else { return };
        let children: Vec<usize> = self.children(base).collect();
        for &child in &children {
            if self.matches_segment(child, first) {
                if rest.is_empty() {
                    out.push(child);
                } else {
                    self.search(Some(child), rest, out);
                }
            }
        }
        for &child in &children {
            self.search(Some(child), segments, out);
        }
    }

    /// `sim.getObject(path, {index})`: the handle, or `None` when nothing matches.
    pub fn find(&self, path: &str, index: Option<i64>) -> Option<i64> {
        let body = path.strip_prefix('/')?;
        let mut segments: Vec<Segment> = body.split('/').map(parse_segment).collect::<Option<_>>()?;
        // `{n}` at the very end applies only without an `index` option.
        let nth = segments.last_mut().and_then(|s| s.nth.take());
        let mut found = Vec::new();
        self.search(None, &segments, &mut found);
        let mut seen = Vec::with_capacity(found.len());
        for f in found {
            if !seen.contains(&f) {
                seen.push(f);
            }
        }
        let pick = match index {
            Some(i) if i >= 0 => i as usize,
            _ => nth.unwrap_or(0),
        };
        seen.get(pick).map(|i| self.objects[*i].handle)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joints_come_in_kinematic_order_by_index_and_the_tip_is_found() {
        let scene = Scene::new(SceneKind::Ur10);
        let joints: Vec<i64> = (0..6).map(|i| scene.find("/UR10/joint", Some(i)).unwrap()).collect();
        for (i, h) in joints.iter().enumerate() {
            assert_eq!(scene.object(*h).unwrap().kind, Kind::Joint(i));
            assert_eq!(scene.joint(i), Some(*h));
        }
        assert_eq!(scene.find("/UR10/joint", Some(6)), None);
        assert_eq!(scene.find("/UR10/joint{2}", None), Some(joints[2]));
        assert_eq!(scene.find("/UR10/joint/link/joint", None), Some(joints[1]));
        assert_eq!(scene.object(scene.find("/UR10/connection", None).unwrap()).unwrap().kind, Kind::Tip);
        assert_eq!(scene.find("/UR1*", None), scene.find("/UR10", None));
        assert_eq!(scene.find("/UR5", None), None);
        assert_eq!(scene.find("UR10", None), None, "a path starts with /");
        assert_eq!(scene.find("/UR10[1]", None), None);
        assert!(scene.find("/UR10[0]", None).is_some());
    }

    #[test]
    fn legacy_names_and_an_empty_scene() {
        let legacy = Scene::new(SceneKind::Ur10Legacy);
        assert_eq!(legacy.find("/UR10/joint", Some(0)), None);
        let j3 = legacy.find("/UR10_joint3", None).unwrap();
        assert_eq!(legacy.object(j3).unwrap().kind, Kind::Joint(2));
        assert_eq!(Scene::new(SceneKind::Empty).find("/UR10", None), None);
    }
}
