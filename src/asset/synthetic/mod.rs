//! Synthetic articulated objects in six categories, written in the PartNet-Mobility format so that one loader
//! reads real and synthetic data. Sizes are in metres; every object is a deterministic function of
//! (category, index, seed).

mod builder;
mod door;
mod eyeglasses;
mod laptop;
mod storage_furniture;
mod table;
mod trash_can;
mod write;

pub use builder::{Mount, SyntheticJoint, SyntheticLink, SyntheticObject, boxes, cuboid};
pub use write::write_dataset;

use rand::SeedableRng;
use rand::rngs::StdRng;

use crate::graph::{category_key, stable_hash};

/// The categories the generator knows: the paper's Table 1 category and its Table 3 groups.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    StorageFurniture,
    Table,
    Door,
    Laptop,
    Eyeglasses,
    TrashCan,
}

impl Category {
    pub const ALL: [Category; 6] = [
        Category::StorageFurniture,
        Category::Table,
        Category::Door,
        Category::Laptop,
        Category::Eyeglasses,
        Category::TrashCan,
    ];

    /// The command-line spelling: `storage_furniture`.
    pub fn name(self) -> &'static str {
        match self {
            Category::StorageFurniture => "storage_furniture",
            Category::Table => "table",
            Category::Door => "door",
            Category::Laptop => "laptop",
            Category::Eyeglasses => "eyeglasses",
            Category::TrashCan => "trash_can",
        }
    }

    /// PartNet-Mobility's spelling in `meta.json`: `StorageFurniture`.
    pub fn meta_name(self) -> &'static str {
        match self {
            Category::StorageFurniture => "StorageFurniture",
            Category::Table => "Table",
            Category::Door => "Door",
            Category::Laptop => "Laptop",
            Category::Eyeglasses => "Eyeglasses",
            Category::TrashCan => "TrashCan",
        }
    }

    /// Accepts either spelling.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|c| category_key(c.name()) == category_key(name))
    }

    /// Every part name this category uses; all are in the shipped name table.
    pub fn part_names(self) -> &'static [&'static str] {
        match self {
            Category::StorageFurniture => &["furniture_body", "drawer", "rotation_door", "handle"],
            Category::Table => &["tabletop", "drawer", "handle"],
            Category::Door => &["door_frame", "door", "handle"],
            Category::Laptop => &["laptop_base", "screen"],
            Category::Eyeglasses => &["glasses_frame", "temple"],
            Category::TrashCan => &["trashcan_body", "lid", "drawer"],
        }
    }
}

impl std::fmt::Display for Category {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The folder name of instance `index` of `category` for `seed`: `<category>_<seed>_<index>`.
pub fn instance_id(category: Category, index: usize, seed: u64) -> String {
    format!("{}_{seed}_{index:04}", category.name())
}

/// Instance `index` of `category` for `seed`, in the folder [`instance_id`] names.
pub fn generate(category: Category, index: usize, seed: u64) -> SyntheticObject {
    let id = instance_id(category, index, seed);
    let mut rng = StdRng::seed_from_u64(stable_hash(&[
        &seed.to_le_bytes(),
        category.name().as_bytes(),
        &index.to_le_bytes(),
    ]));
    match category {
        Category::StorageFurniture => storage_furniture::generate(id, &mut rng),
        Category::Table => table::generate(id, &mut rng),
        Category::Door => door::generate(id, &mut rng),
        Category::Laptop => laptop::generate(id, &mut rng),
        Category::Eyeglasses => eyeglasses::generate(id, &mut rng),
        Category::TrashCan => trash_can::generate(id, &mut rng),
    }
}

/// A handle bar: a thin box standing `reach` out of a front face at x = `front`.
fn handle_bar(
    front: f64,
    centre: [f64; 2],
    length: f64,
    vertical: bool,
    reach: f64,
) -> crate::asset::TriMesh {
    let (hy, hz) = if vertical {
        (0.008, length / 2.0)
    } else {
        (length / 2.0, 0.008)
    };
    cuboid(
        [front, centre[0] - hy, centre[1] - hz],
        [front + reach, centre[0] + hy, centre[1] + hz],
    )
}

/// A carcass open at the front (+x): bottom, top, two sides and a back, panels of thickness `t`.
fn open_front_shell(x: [f64; 2], y: [f64; 2], h: f64, t: f64) -> crate::asset::TriMesh {
    let ([x0, x1], [y0, y1]) = (x, y);
    boxes(&[
        ([x0, y0, 0.0], [x1, y1, t]),
        ([x0, y0, h - t], [x1, y1, h]),
        ([x0, y0, t], [x1, y0 + t, h - t]),
        ([x0, y1 - t, t], [x1, y1, h - t]),
        ([x0, y0 + t, t], [x0 + t, y1 - t, h - t]),
    ])
}

/// A drawer: a front panel over [y0, y1] x [z0, z1] ending at x = `front`, and an open tray behind it reaching
/// back to x = `back`, with walls up to `wall_top`.
fn drawer_mesh(
    front: f64,
    back: f64,
    slot: [f64; 4],
    wall_top: f64,
    t: f64,
) -> crate::asset::TriMesh {
    let [y0, y1, z0, z1] = slot;
    boxes(&[
        ([front - t, y0, z0], [front, y1, z1]),
        ([back, y0 + t, z0], [front - t, y1 - t, z0 + t]),
        ([back, y0 + t, z0 + t], [front - t, y0 + 2.0 * t, wall_top]),
        ([back, y1 - 2.0 * t, z0 + t], [front - t, y1 - t, wall_top]),
        (
            [back, y0 + 2.0 * t, z0 + t],
            [back + t, y1 - 2.0 * t, wall_top],
        ),
    ])
}
