//! The worked examples the skill prompt shows, written for the house world: a task, what the robot sees, its
//! reasoning, and the skills that do it by name (a prompt builder fills in their ids from the episode's list and
//! leaves out an example naming a skill the list does not have). The first four use EB-ALFRED-like skills, the
//! last two the rearrangement skills.

/// One worked example.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SkillExample {
    /// The task.
    pub task: &'static str,
    /// What the robot sees.
    pub visual: &'static str,
    /// Its reasoning.
    pub reasoning: &'static str,
    /// The skills that do it, by name.
    pub skills: &'static [&'static str],
}

/// The examples, in the order the prompt shows them.
pub const SKILL_EXAMPLES: &[SkillExample] = &[
    SkillExample {
        task: "Switch on the television.",
        visual: "A living room with a sofa; no television in view.",
        reasoning: "The television is not in view, so find it first, then switch it on.",
        skills: &["find a television", "turn on the television"],
    },
    SkillExample {
        task: "Put the apple in the fridge.",
        visual: "A kitchen counter with a red apple on it; the fridge is to the left.",
        reasoning: "Take the apple, then go to the fridge, open it and put the apple inside.",
        skills: &[
            "find a apple",
            "pick up the apple",
            "find a fridge",
            "open the fridge",
            "put down the object in hand",
        ],
    },
    SkillExample {
        task: "Warm up the bread and leave it in the microwave.",
        visual: "A kitchen with bread on the table and a closed microwave on the counter.",
        reasoning: "Carry the bread to the microwave, put it inside, close the door and switch it on to heat it.",
        skills: &[
            "find a bread",
            "pick up the bread",
            "find a microwave",
            "open the microwave",
            "put down the object in hand",
            "close the microwave",
            "turn on the microwave",
        ],
    },
    SkillExample {
        task: "Close the microwave.",
        visual: "An open microwave on the counter, close by.",
        reasoning: "My last plan stopped: the microwave was out of reach. Find it again, then close it.",
        skills: &["find a microwave", "close the microwave"],
    },
    SkillExample {
        task: "Put the apple in the fridge.",
        visual: "A kitchen; a red apple on the counter, the fridge closed.",
        reasoning: "The fridge is closed, so open it before placing the apple there.",
        skills: &[
            "navigate to the counter in the kitchen",
            "pick up the apple",
            "navigate to the fridge in the kitchen",
            "open the fridge in the kitchen",
            "place at the fridge in the kitchen",
        ],
    },
    SkillExample {
        task: "Take the milk out of the fridge and leave it on the table.",
        visual: "A kitchen with a closed fridge; a table by the window.",
        reasoning: "My last pick up failed: the fridge was closed. Open it, take the bottle, then carry it to the table.",
        skills: &[
            "open the fridge in the kitchen",
            "pick up the bottle",
            "navigate to the table in the kitchen",
            "place at the table in the kitchen",
        ],
    },
];
