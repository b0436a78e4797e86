//! The object catalogue: every category the house world knows, with its properties and default size.

/// Whether a category stands on the floor (and blocks the agent) or is a small item resting on or in something.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// Floor-standing furniture or an appliance on a counter; never moves.
    Fixture,
    /// A small item on a surface or inside a receptacle.
    Item,
}

/// One category's properties (serialised for the Python backends, which build the same objects).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Category {
    /// Name used in ids, labels and instructions.
    pub name: &'static str,
    /// Fixture or item.
    pub kind: Kind,
    /// Can be picked up.
    pub pickable: bool,
    /// Can be opened and closed.
    pub openable: bool,
    /// Can be switched on and off.
    pub toggleable: bool,
    /// Things can be placed inside (when open, if openable).
    pub receptacle: bool,
    /// Things can be placed on top.
    pub surface: bool,
    /// Extent east-west, north-south, up, metres, when facing south or north.
    pub size: [f64; 3],
    /// Height of the inner floor where contents rest, as a fraction of the height.
    pub inner_floor: f64,
    /// Height of the surface things rest on, as a fraction of the height (a sofa's seat is below its back).
    pub top: f64,
    /// Heats what is inside it while switched on (a microwave).
    pub heats: bool,
    /// Cools what is inside it while closed (a fridge).
    pub cools: bool,
    /// Can be sliced with a held knife (then it stays one object, in slices).
    pub sliceable: bool,
    /// While switched on, cleans what is inside the receptacle it stands on (a faucet on a sink).
    pub cleans: bool,
}

const fn fixture(name: &'static str, size: [f64; 3]) -> Category {
    Category {
        name,
        kind: Kind::Fixture,
        pickable: false,
        openable: false,
        toggleable: false,
        receptacle: false,
        surface: false,
        size,
        inner_floor: 0.1,
        top: 1.0,
        heats: false,
        cools: false,
        sliceable: false,
        cleans: false,
    }
}

const fn sliceable(name: &'static str, size: [f64; 3]) -> Category {
    Category { sliceable: true, ..item(name, size) }
}

const fn item(name: &'static str, size: [f64; 3]) -> Category {
    Category { kind: Kind::Item, pickable: true, ..fixture(name, size) }
}

/// Every category, sorted by name.
pub const CATALOGUE: &[Category] = &[
    sliceable("apple", [0.09, 0.09, 0.09]),
    Category { surface: true, ..fixture("bed", [1.4, 2.0, 0.55]) },
    item("book", [0.17, 0.23, 0.05]),
    item("bottle", [0.08, 0.08, 0.26]),
    Category { pickable: false, receptacle: true, ..item("bowl", [0.2, 0.2, 0.09]) },
    item("box", [0.3, 0.26, 0.22]),
    sliceable("bread", [0.26, 0.13, 0.12]),
    Category { openable: true, receptacle: true, inner_floor: 0.12, ..fixture("cabinet", [0.9, 0.5, 0.9]) },
    Category { toggleable: true, ..fixture("coffee_machine", [0.28, 0.3, 0.38]) },
    Category { surface: true, ..fixture("counter", [1.6, 0.6, 0.9]) },
    Category { toggleable: true, ..fixture("desk_lamp", [0.18, 0.18, 0.42]) },
    Category { openable: true, receptacle: true, inner_floor: 0.15, ..fixture("drawer", [0.7, 0.5, 0.75]) },
    Category { toggleable: true, cleans: true, ..fixture("faucet", [0.08, 0.14, 0.3]) },
    Category { openable: true, receptacle: true, inner_floor: 0.42, cools: true, ..fixture("fridge", [0.8, 0.7, 1.8]) },
    Category { toggleable: true, ..item("kettle", [0.2, 0.18, 0.26]) },
    item("knife", [0.26, 0.04, 0.02]),
    Category { toggleable: true, ..fixture("lamp", [0.35, 0.35, 1.5]) },
    sliceable("lettuce", [0.16, 0.16, 0.14]),
    Category {
        openable: true,
        toggleable: true,
        receptacle: true,
        inner_floor: 0.1,
        heats: true,
        ..fixture("microwave", [0.5, 0.38, 0.3])
    },
    item("mug", [0.1, 0.1, 0.12]),
    Category {
        openable: true,
        toggleable: true,
        receptacle: true,
        inner_floor: 0.2,
        ..fixture("oven", [0.7, 0.6, 0.9])
    },
    Category { pickable: false, surface: true, ..item("plate", [0.26, 0.26, 0.03]) },
    sliceable("potato", [0.11, 0.08, 0.07]),
    item("remote", [0.06, 0.19, 0.03]),
    Category { surface: true, ..fixture("shelf", [1.0, 0.4, 1.1]) },
    Category { receptacle: true, inner_floor: 0.75, ..fixture("sink", [0.8, 0.6, 0.9]) },
    Category { surface: true, top: 0.55, ..fixture("sofa", [1.8, 0.85, 0.8]) },
    Category { surface: true, ..fixture("table", [1.2, 0.8, 0.75]) },
    Category { toggleable: true, ..fixture("television", [1.0, 0.14, 0.62]) },
    Category { toggleable: true, ..fixture("toaster", [0.3, 0.2, 0.2]) },
    sliceable("tomato", [0.08, 0.08, 0.07]),
];

/// The category with this name.
pub fn category(name: &str) -> Option<&'static Category> {
    CATALOGUE.iter().find(|c| c.name == name)
}

/// Named colours objects are painted in; instructions use the names to tell instances apart.
pub const COLOURS: &[(&str, [u8; 3])] = &[
    ("red", [200, 40, 40]),
    ("green", [50, 160, 60]),
    ("blue", [50, 90, 210]),
    ("yellow", [225, 200, 40]),
    ("white", [235, 235, 230]),
    ("black", [40, 40, 45]),
    ("brown", [130, 85, 50]),
    ("grey", [140, 140, 145]),
    ("orange", [235, 130, 30]),
    ("purple", [130, 60, 170]),
];

/// The RGB of a colour name.
pub fn colour(name: &str) -> Option<[u8; 3]> {
    COLOURS.iter().find(|(n, _)| *n == name).map(|(_, c)| *c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catalogue_is_sorted_and_large_enough() {
        assert!(CATALOGUE.len() >= 20);
        let names: Vec<&str> = CATALOGUE.iter().map(|c| c.name).collect();
        let mut sorted = names.clone();
        sorted.sort_unstable();
        assert_eq!(names, sorted);
        assert!(category("fridge").is_some_and(|c| c.openable && c.receptacle));
        assert!(category("toaster").is_some_and(|c| c.toggleable && !c.pickable));
    }
}
