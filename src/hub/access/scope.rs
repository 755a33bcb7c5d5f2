//! What a key may do (`actions`) and to which agents (`agents`): the action catalogue, action grants
//! (`agents.read`, `agents.*`, `*`) and agent patterns (`team-a-*` over agent ids and names).

use std::fmt;

/// One thing a request does, as keys grant it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Action {
    /// See agents, their history, clauses, policies and exports; watch their streams; evaluate.
    AgentsRead,
    /// Ask an agent for an action.
    AgentsAct,
    /// Train, pause, resume and stop agents.
    AgentsTrain,
    /// Create, delete, import and prune agents; build compact policies.
    AgentsWrite,
    /// See sweeps.
    SweepsRead,
    /// Create, cancel and delete sweeps.
    SweepsWrite,
    /// Serve a remote environment to an agent.
    EnvConnect,
    /// Read `/metrics`.
    MetricsRead,
    /// Manage keys and read the audit trail.
    KeysAdmin,
}

impl Action {
    /// Every action, in the catalogue's order.
    pub const ALL: [Action; 9] = [
        Action::AgentsRead,
        Action::AgentsAct,
        Action::AgentsTrain,
        Action::AgentsWrite,
        Action::SweepsRead,
        Action::SweepsWrite,
        Action::EnvConnect,
        Action::MetricsRead,
        Action::KeysAdmin,
    ];

    /// Its name in keys and docs, e.g. `agents.read`.
    pub fn as_str(self) -> &'static str {
        match self {
            Action::AgentsRead => "agents.read",
            Action::AgentsAct => "agents.act",
            Action::AgentsTrain => "agents.train",
            Action::AgentsWrite => "agents.write",
            Action::SweepsRead => "sweeps.read",
            Action::SweepsWrite => "sweeps.write",
            Action::EnvConnect => "env.connect",
            Action::MetricsRead => "metrics.read",
            Action::KeysAdmin => "keys.admin",
        }
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// An entry of a key's `actions`: one action, every action of a group (`agents.*`), or all (`*`).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct ActionGrant(String);

impl TryFrom<String> for ActionGrant {
    type Error = String;

    fn try_from(text: String) -> Result<Self, String> {
        Self::parse(&text)
    }
}

impl From<ActionGrant> for String {
    fn from(grant: ActionGrant) -> Self {
        grant.0
    }
}

impl ActionGrant {
    /// A grant, if `text` names an action, a group of them followed by `.*`, or is `*`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let known = text == "*"
            || Action::ALL.iter().any(|a| a.as_str() == text)
            || text.strip_suffix(".*").is_some_and(|group| {
                Action::ALL
                    .iter()
                    .any(|a| a.as_str().split('.').next() == Some(group))
            });
        if known {
            Ok(Self(text.to_string()))
        } else {
            let names: Vec<&str> = Action::ALL.iter().map(|a| a.as_str()).collect();
            Err(format!(
                "unknown action {text:?}: an action is one of {}, a group such as agents.*, or *",
                names.join(", ")
            ))
        }
    }

    /// Whether it grants `action`.
    pub fn grants(&self, action: Action) -> bool {
        let name = action.as_str();
        self.0 == "*"
            || self.0 == name
            || self
                .0
                .strip_suffix('*')
                .is_some_and(|prefix| name.starts_with(prefix))
    }

    /// The grant as written.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

/// An entry of a key's `agents`: an agent id or name, with `*` standing for any run of characters.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct AgentPattern(String);

impl TryFrom<String> for AgentPattern {
    type Error = String;

    fn try_from(text: String) -> Result<Self, String> {
        Self::parse(&text)
    }
}

impl From<AgentPattern> for String {
    fn from(pattern: AgentPattern) -> Self {
        pattern.0
    }
}

impl AgentPattern {
    /// Longest pattern, in characters.
    pub const MAX_CHARS: usize = 64;

    /// A pattern, if it has 1 to 64 characters and none is a control character.
    pub fn parse(text: &str) -> Result<Self, String> {
        if text.is_empty() || text.chars().count() > Self::MAX_CHARS {
            return Err(format!(
                "agent pattern {text:?} must be 1 to {} characters",
                Self::MAX_CHARS
            ));
        }
        if text.chars().any(char::is_control) {
            return Err(format!("agent pattern {text:?} has a control character"));
        }
        Ok(Self(text.to_string()))
    }

    /// Whether the pattern matches all of `text`.
    pub fn matches(&self, text: &str) -> bool {
        glob_matches(self.0.as_bytes(), text.as_bytes())
    }

    /// Whether it matches every agent (it is `*`, or only stars).
    pub fn is_everything(&self) -> bool {
        self.0.bytes().all(|b| b == b'*')
    }

    /// The pattern as written.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

/// Whether `pattern` (with `*` for any run) matches all of `text`: the greedy two-pointer match,
/// linear in practice and never exponential.
fn glob_matches(pattern: &[u8], text: &[u8]) -> bool {
    let (mut p, mut t) = (0, 0);
    let mut retry: Option<(usize, usize)> = None;
    while t < text.len() {
        if p < pattern.len() && pattern[p] == b'*' {
            retry = Some((p, t));
            p += 1;
        } else if p < pattern.len() && pattern[p] == text[t] {
            p += 1;
            t += 1;
        } else if let Some((star, from)) = retry {
            p = star + 1;
            t = from + 1;
            retry = Some((star, from + 1));
        } else {
            return false;
        }
    }
    pattern[p..].iter().all(|&b| b == b'*')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grants_cover_their_action_their_group_or_everything() {
        let read = ActionGrant::parse("agents.read").unwrap();
        assert!(read.grants(Action::AgentsRead));
        assert!(!read.grants(Action::AgentsAct));
        let agents = ActionGrant::parse("agents.*").unwrap();
        assert!(agents.grants(Action::AgentsWrite));
        assert!(!agents.grants(Action::SweepsRead));
        let all = ActionGrant::parse("*").unwrap();
        assert!(Action::ALL.iter().all(|&a| all.grants(a)));
    }

    #[test]
    fn unknown_actions_and_groups_are_refused_with_the_catalogue() {
        for text in ["agents.fly", "robots.*", "", "agents", "agents.read.*"] {
            let error = ActionGrant::parse(text).unwrap_err();
            assert!(error.contains("agents.read"), "{error}");
        }
    }

    #[test]
    fn patterns_match_whole_ids_and_names_with_stars_for_any_run() {
        let team = AgentPattern::parse("team-a-*").unwrap();
        assert!(team.matches("team-a-cartpole"));
        assert!(team.matches("team-a-"));
        assert!(!team.matches("team-b-cartpole"));
        assert!(!team.matches("my-team-a-x"));
        let middle = AgentPattern::parse("a*b*c").unwrap();
        assert!(middle.matches("abc") && middle.matches("axxbyyc") && !middle.matches("axxbyy"));
        assert!(AgentPattern::parse("0a1b2c3d").unwrap().matches("0a1b2c3d"));
        assert!(AgentPattern::parse("*").unwrap().is_everything());
        assert!(AgentPattern::parse("").is_err());
        assert!(AgentPattern::parse("a\nb").is_err());
        assert!(AgentPattern::parse(&"x".repeat(65)).is_err());
    }
}
