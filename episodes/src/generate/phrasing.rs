//! Instruction templates: several phrasings per family, `{t}` the target, `{x}`/`{y}` the second and third.

/// Phrasings for switching something on.
pub const TURN_ON: &[&str] =
    &["Turn on the {t}.", "Switch the {t} on.", "Please power on the {t}, then report success."];
/// Phrasings for switching something off.
pub const TURN_OFF: &[&str] =
    &["Turn off the {t}.", "Switch the {t} off.", "Please power down the {t} and report when done."];
/// Phrasings for opening.
pub const OPEN: &[&str] = &["Open the {t}.", "Please open the {t}.", "Open the {t}, then report success."];
/// Phrasings for closing.
pub const CLOSE: &[&str] = &["Close the {t}.", "Please shut the {t}.", "Close the {t}, then report success."];
/// Phrasings for picking up.
pub const PICK: &[&str] = &["Pick up the {t}.", "Grab the {t}.", "Take the {t} in your hand, then report success."];
/// Distance approach.
pub const APPROACH: &[&str] = &[
    "Walk up to the {t} and stop within a metre of it.",
    "Go to the {t} and stay where you can see it.",
    "Approach the {t} until you are right next to it.",
];
/// View search.
pub const LOOK: &[&str] =
    &["Find the {t} and look at it.", "Turn until you can see the {t}.", "Locate the {t} and keep it in view."];
/// State verification, open.
pub const ASK_OPEN: &[&str] =
    &["Is the {t} open? Report yes or no.", "Check whether the {t} is open, and answer yes or no."];
/// State verification, on.
pub const ASK_ON: &[&str] =
    &["Is the {t} switched on? Report yes or no.", "Check whether the {t} is on, and answer yes or no."];
/// Search-and-interact prefixes (the Capek 0.5 report's own example: "Find the toaster, turn it on, then report success").
pub const FIND_TURN_ON: &[&str] =
    &["Find the {t}, turn it on, then report success.", "Search the house for the {t} and switch it on."];
/// Search and switch off.
pub const FIND_TURN_OFF: &[&str] =
    &["Find the {t}, turn it off, then report success.", "Search the house for the {t} and switch it off."];
/// Search and open.
pub const FIND_OPEN: &[&str] = &["Find the {t} and open it.", "Search for the {t}, open it, then report success."];
/// Search and close.
pub const FIND_CLOSE: &[&str] = &["Find the {t} and close it.", "Search for the {t}, shut it, then report success."];
/// Search and pick.
pub const FIND_PICK: &[&str] = &["Find the {t} and pick it up.", "Search for the {t} and take it."];
/// Put something in a receptacle.
pub const PUT_IN: &[&str] =
    &["Put the {x} in the {y}.", "Place the {x} inside the {y}.", "Move the {x} into the {y}, then report success."];
/// Put something on a surface.
pub const PUT_ON: &[&str] =
    &["Put the {x} on the {y}.", "Place the {x} on top of the {y}.", "Move the {x} onto the {y}, then report success."];
/// Two switches in order.
pub const TWO_ON: &[&str] = &["Turn on the {x}, then turn on the {y}.", "First switch on the {x}, then the {y}."];

/// Fills a template.
pub fn fill(template: &str, t: &str, x: &str, y: &str) -> String {
    template.replace("{t}", t).replace("{x}", x).replace("{y}", y)
}
