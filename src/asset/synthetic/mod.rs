//! Synthetic articulated objects in 27 categories, written in the PartNet-Mobility format so that one loader
//! reads real and synthetic data: the paper's six, and twenty-one more after the real categories of
//! PartNet-Mobility, with their part names and kinematic trees. Sizes are in metres; every object is a deterministic function of
//! (category, index, seed).

mod appliance;
mod builder;
mod chair;
mod container;
mod door;
mod eyeglasses;
mod fixture;
mod handheld;
mod laptop;
mod storage_furniture;
mod table;
mod trash_can;
mod write;

pub use builder::{
    GENERATOR_VERSION, Mount, SyntheticJoint, SyntheticLink, SyntheticObject, boxes, cuboid, prism,
};
pub use write::write_dataset;

use rand::SeedableRng;
use rand::rngs::StdRng;

use crate::graph::{category_key, stable_hash};

/// The categories the generator knows: the paper's Table 1 category and its Table 3 groups first, then the
/// other categories of PartNet-Mobility's objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    StorageFurniture,
    Table,
    Door,
    Laptop,
    Eyeglasses,
    TrashCan,
    Microwave,
    Oven,
    Refrigerator,
    Dishwasher,
    Toaster,
    Box,
    Bucket,
    Bottle,
    KitchenPot,
    Suitcase,
    Knife,
    Stapler,
    Scissors,
    Remote,
    Keyboard,
    Camera,
    Faucet,
    Window,
    Switch,
    Fan,
    Chair,
}

impl Category {
    pub const ALL: [Category; 27] = [
        Category::StorageFurniture,
        Category::Table,
        Category::Door,
        Category::Laptop,
        Category::Eyeglasses,
        Category::TrashCan,
        Category::Microwave,
        Category::Oven,
        Category::Refrigerator,
        Category::Dishwasher,
        Category::Toaster,
        Category::Box,
        Category::Bucket,
        Category::Bottle,
        Category::KitchenPot,
        Category::Suitcase,
        Category::Knife,
        Category::Stapler,
        Category::Scissors,
        Category::Remote,
        Category::Keyboard,
        Category::Camera,
        Category::Faucet,
        Category::Window,
        Category::Switch,
        Category::Fan,
        Category::Chair,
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
            Category::Microwave => "microwave",
            Category::Oven => "oven",
            Category::Refrigerator => "refrigerator",
            Category::Dishwasher => "dishwasher",
            Category::Toaster => "toaster",
            Category::Box => "box",
            Category::Bucket => "bucket",
            Category::Bottle => "bottle",
            Category::KitchenPot => "kitchen_pot",
            Category::Suitcase => "suitcase",
            Category::Knife => "knife",
            Category::Stapler => "stapler",
            Category::Scissors => "scissors",
            Category::Remote => "remote",
            Category::Keyboard => "keyboard",
            Category::Camera => "camera",
            Category::Faucet => "faucet",
            Category::Window => "window",
            Category::Switch => "switch",
            Category::Fan => "fan",
            Category::Chair => "chair",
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
            Category::Microwave => "Microwave",
            Category::Oven => "Oven",
            Category::Refrigerator => "Refrigerator",
            Category::Dishwasher => "Dishwasher",
            Category::Toaster => "Toaster",
            Category::Box => "Box",
            Category::Bucket => "Bucket",
            Category::Bottle => "Bottle",
            Category::KitchenPot => "KitchenPot",
            Category::Suitcase => "Suitcase",
            Category::Knife => "Knife",
            Category::Stapler => "Stapler",
            Category::Scissors => "Scissors",
            Category::Remote => "Remote",
            Category::Keyboard => "Keyboard",
            Category::Camera => "Camera",
            Category::Faucet => "Faucet",
            Category::Window => "Window",
            Category::Switch => "Switch",
            Category::Fan => "Fan",
            Category::Chair => "Chair",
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
            Category::Table => &["furniture_body", "drawer", "handle"],
            Category::Door => &["door_frame", "rotation_door", "handle"],
            Category::Laptop => &["laptop_base", "screen"],
            Category::Eyeglasses => &["glasses_body", "leg"],
            Category::TrashCan => &["trashcan_body", "lid", "drawer"],
            Category::Microwave => &["microwave_body", "door", "knob", "button", "rotation_tray"],
            Category::Oven => &["oven_body", "door", "knob", "button", "translation_tray"],
            Category::Refrigerator => &["refrigerator_body", "door"],
            Category::Dishwasher => &["dishwasher_body", "rotation_door"],
            Category::Toaster => &["toaster_body", "slider", "knob"],
            Category::Box => &["box_body", "rotation_lid"],
            Category::Bucket => &["bucket_body", "handle"],
            Category::Bottle => &["bottle_body", "rotation_lid", "translation_lid"],
            Category::KitchenPot => &["pot_body", "lid"],
            Category::Suitcase => &["suitcase_body", "rotation_handle"],
            Category::Knife => &["knife_body", "translation_blade", "rotation_blade"],
            Category::Stapler => &["stapler_base", "lid", "stapler_body"],
            Category::Scissors => &["leg"],
            Category::Remote => &["remote_base", "button"],
            Category::Keyboard => &["keyboard_base", "key"],
            Category::Camera => &["camera_body", "lens", "lid", "button", "knob"],
            Category::Faucet => &["faucet_base", "switch", "spout"],
            Category::Window => &["window_frame", "rotation_window", "translation_window"],
            Category::Switch => &["switch_frame", "toggle_button"],
            Category::Fan => &["fan_frame", "rotor"],
            Category::Chair => &["chair_leg", "caster", "wheel", "seat"],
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

/// Whether `root` holds instance `index` of `category` for `seed` whole, as this generator version writes it.
pub fn is_generated(root: &std::path::Path, category: Category, index: usize, seed: u64) -> bool {
    builder::is_current(&root.join(instance_id(category, index, seed)))
}

/// Instance `index` of `category` for `seed`, in the folder [`instance_id`] names. Each category builds its
/// object with the front facing +x and z up; the object is then turned to face −x, PartNet-Mobility's way.
pub fn generate(category: Category, index: usize, seed: u64) -> SyntheticObject {
    let id = instance_id(category, index, seed);
    let mut rng = StdRng::seed_from_u64(stable_hash(&[
        &seed.to_le_bytes(),
        category.name().as_bytes(),
        &index.to_le_bytes(),
    ]));
    let mut object = match category {
        Category::StorageFurniture => storage_furniture::generate(id, &mut rng),
        Category::Table => table::generate(id, &mut rng),
        Category::Door => door::generate(id, &mut rng),
        Category::Laptop => laptop::generate(id, &mut rng),
        Category::Eyeglasses => eyeglasses::generate(id, &mut rng),
        Category::TrashCan => trash_can::generate(id, &mut rng),
        Category::Microwave => appliance::microwave(id, &mut rng),
        Category::Oven => appliance::oven(id, &mut rng),
        Category::Refrigerator => appliance::refrigerator(id, &mut rng),
        Category::Dishwasher => appliance::dishwasher(id, &mut rng),
        Category::Toaster => appliance::toaster(id, &mut rng),
        Category::Box => container::cardboard_box(id, &mut rng),
        Category::Bucket => container::bucket(id, &mut rng),
        Category::Bottle => container::bottle(id, &mut rng),
        Category::KitchenPot => container::kitchen_pot(id, &mut rng),
        Category::Suitcase => container::suitcase(id, &mut rng),
        Category::Knife => handheld::knife(id, &mut rng),
        Category::Stapler => handheld::stapler(id, &mut rng),
        Category::Scissors => handheld::scissors(id, &mut rng),
        Category::Remote => handheld::remote(id, &mut rng),
        Category::Keyboard => handheld::keyboard(id, &mut rng),
        Category::Camera => handheld::camera(id, &mut rng),
        Category::Faucet => fixture::faucet(id, &mut rng),
        Category::Window => fixture::window(id, &mut rng),
        Category::Switch => fixture::switch(id, &mut rng),
        Category::Fan => fixture::fan(id, &mut rng),
        Category::Chair => chair::generate(id, &mut rng),
    };
    object.face_negative_x();
    object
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
