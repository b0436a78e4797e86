//! The words of the skill suite's instructions: how each subset names objects and wraps the task.

/// What common-sense instructions call a category: by its use or by what people know of it (never its name).
pub const KNOWLEDGE: &[(&str, &[&str])] = &[
    ("apple", &["the fruit said to keep the doctor away", "the crunchy orchard fruit"]),
    ("bread", &["the loaf you would make toast from", "the baked loaf"]),
    ("potato", &["the vegetable chips are made from", "the starchy tuber"]),
    ("tomato", &["the fruit ketchup is made from", "the juicy fruit used in a salsa"]),
    ("lettuce", &["the leafy green for a salad", "the head of salad leaves"]),
    ("mug", &["something to drink hot coffee from", "the cup with a handle"]),
    ("bottle", &["the container with a narrow neck", "something that holds a drink"]),
    ("book", &["something to read", "the bound pages"]),
    ("remote", &["the thing that changes the television channel", "what you point at the TV"]),
    ("knife", &["something to cut bread with", "the blade from the kitchen"]),
    ("kettle", &["what boils water for tea", "the thing that boils water"]),
    ("box", &["the cardboard container", "the container for packing things"]),
    ("fridge", &["the appliance that keeps food cold", "the appliance the milk is kept cold in"]),
    ("microwave", &["the appliance that warms food in a minute", "the small oven with a turntable"]),
    ("cabinet", &["the cupboard", "the cupboard with a door"]),
    ("drawer", &["the chest of drawers", "the chest socks are kept in"]),
    ("sink", &["the basin the dishes are washed in", "the basin with the tap"]),
    ("table", &["the surface meals are eaten at", "the dining surface with four legs"]),
    ("counter", &["the kitchen worktop", "the surface where food is prepared"]),
    ("shelf", &["the rack books are kept on", "the rack on the wall"]),
    ("sofa", &["the couch", "the seat for three in front of the television"]),
    ("bed", &["the thing you sleep on", "the mattress you lie on at night"]),
    ("plate", &["what dinner is served on", "the flat dish"]),
    ("bowl", &["what cereal is eaten from", "the deep dish"]),
    ("lamp", &["the standing light", "the tall light on the floor"]),
    ("desk_lamp", &["the small light on the desk", "the reading light on the desk"]),
];

/// Openings and closings of complex instructions: a preference or a story around the task.
pub const PREAMBLES: &[&str] = &[
    "I've had a long day and the house is a bit of a mess, so I'd appreciate a hand.",
    "Guests are coming over in an hour and I want things in order before they arrive.",
    "My back is sore today, so could you do something for me while I rest?",
    "Before you start anything else, listen carefully, because I only want one thing done.",
    "I was going to do this myself, but I'm running late for work.",
];

/// Preferences that do not change the task.
pub const PREFERENCES: &[&str] = &[
    "Take your time, there is no rush.",
    "Please be careful not to knock anything over on the way.",
    "Don't worry about tidying anything else.",
    "If you can, do it quietly, the baby is asleep.",
];

/// Closings.
pub const CLOSINGS: &[&str] = &["Thanks a lot!", "That's all, thank you.", "I owe you one.", "Cheers."];

/// A skill suite's task, phrased for one subset from its parts: what is done to the object, where it ends.
pub struct TaskWords {
    /// How the object is named.
    pub object: String,
    /// How the place is named (the receptacle or surface, the lamp).
    pub place: String,
    /// The task type.
    pub kind: TaskKind,
    /// Whether the object is sliced first.
    pub sliced: bool,
    /// How the place relation reads ("in", "on").
    pub relation: &'static str,
}

/// ALFRED's task types that the house world has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskKind {
    /// Put an object in or on a place.
    Place,
    /// Put two objects of one category in or on a place (`object` names them both).
    PlaceTwo,
    /// Hold an object with a lamp switched on.
    Examine,
    /// Heat the object, then put it somewhere.
    HeatPlace,
    /// Cool it, then put it somewhere.
    CoolPlace,
    /// Rinse it in a sink, then put it somewhere.
    CleanPlace,
}

/// The task in plain words: "Slice the apple, heat it, and put it on the table."
pub fn explicit(t: &TaskWords) -> String {
    let TaskWords { object, place, kind, sliced, relation } = t;
    let slice = if *sliced { format!("Slice {object}, then ") } else { String::new() };
    let it = if *sliced { "it".to_string() } else { object.clone() };
    let body = match kind {
        TaskKind::Place => format!("put {it} {relation} {place}."),
        TaskKind::PlaceTwo => format!("put {it} {relation} {place}."),
        TaskKind::Examine if *sliced => format!("pick it up and examine it by the light of {place}."),
        TaskKind::Examine => format!("pick up {it} and examine it by the light of {place}."),
        TaskKind::HeatPlace => format!("heat {it} in the microwave and put it {relation} {place}."),
        TaskKind::CoolPlace => format!("cool {it} in the fridge and put it {relation} {place}."),
        TaskKind::CleanPlace => format!("rinse {it} in the sink and put it {relation} {place}."),
    };
    capitalise(&format!("{slice}{body}"))
}

/// The task by purpose and knowledge: "Warm up ... and leave it ...".
pub fn by_knowledge(t: &TaskWords) -> String {
    let TaskWords { object, place, kind, sliced, relation } = t;
    let slice = if *sliced { format!("Cut {object} into pieces, then ") } else { String::new() };
    let it = if *sliced { "them".to_string() } else { object.clone() };
    let body = match kind {
        TaskKind::Place | TaskKind::PlaceTwo => format!("leave {it} {relation} {place}."),
        TaskKind::Examine => format!("hold {it} up to {place} once it is switched on."),
        TaskKind::HeatPlace => format!("warm up {it} and leave {} {relation} {place}.", pronoun(*sliced)),
        TaskKind::CoolPlace => format!("chill {it} and leave {} {relation} {place}.", pronoun(*sliced)),
        TaskKind::CleanPlace => format!("wash {it} and leave {} {relation} {place}.", pronoun(*sliced)),
    };
    capitalise(&format!("{slice}{body}"))
}

/// The plural of a category's name.
pub fn plural(name: &str) -> String {
    match name {
        "knife" => "knives".into(),
        _ if name.ends_with("to") || name.ends_with('x') => format!("{name}es"),
        _ => format!("{name}s"),
    }
}

/// "a" or "an" before a category's name.
pub fn article(name: &str) -> &'static str {
    if name.starts_with(['a', 'e', 'i', 'o', 'u']) { "an" } else { "a" }
}

fn pronoun(plural: bool) -> &'static str {
    if plural { "them" } else { "it" }
}

/// Upper-cases the first letter.
pub fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}
