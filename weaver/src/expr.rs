//! The expression language of weaver's `new_variables`: a small subset of Python/numpy.
//!
//! Supported: numbers, column names, `+ - * / **`, comparisons, `& | ~` (element-wise logic on
//! 0/1 values), parentheses, and the functions of [`Func`] under their `np.` / `numpy.` /
//! `math.` / `ak.` / `awkward.` names. Precedence is Python's: `**` > unary `-` / `~` > `* /`
//! > `+ -` > `&` > `|` > comparisons (which is why configs write `(a == 1) | (b == 2)`).

use std::fmt;

/// A parsed expression.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// A numeric literal.
    Number(f64),
    /// A column or another new variable.
    Var(String),
    /// `-x` or `~x`.
    Unary(UnaryOp, Box<Expr>),
    /// `a op b`.
    Binary(BinaryOp, Box<Expr>, Box<Expr>),
    /// A supported function applied to its arguments.
    Call(Func, Vec<Expr>),
}

/// A unary operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnaryOp {
    /// Arithmetic negation.
    Neg,
    /// Logical not (`~`) of a 0/1 value.
    Not,
}

/// A binary operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinaryOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `**`
    Pow,
    /// `==`
    Eq,
    /// `!=`
    Ne,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `&` (element-wise and)
    And,
    /// `|` (element-wise or)
    Or,
}

/// The functions an expression may call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Func {
    /// Natural logarithm.
    Log,
    /// Exponential.
    Exp,
    /// Hyperbolic tangent.
    Tanh,
    /// `sqrt(a² + b²)`.
    Hypot,
    /// Absolute value.
    Abs,
    /// Square root.
    Sqrt,
    /// `clip(x, lo, hi)`.
    Clip,
    /// Ones with the shape of the argument.
    OnesLike,
    /// Zeros with the shape of the argument.
    ZerosLike,
    /// `where(cond, a, b)`.
    Where,
}

impl Func {
    /// The function called `name` (with its module prefix), if supported.
    pub fn from_name(name: &str) -> Option<Func> {
        let (module, base) = name.rsplit_once('.').unwrap_or(("", name));
        let numeric = matches!(module, "np" | "numpy" | "math");
        let awkward = matches!(module, "ak" | "awkward");
        let f = match base {
            "log" => Func::Log,
            "exp" => Func::Exp,
            "tanh" => Func::Tanh,
            "hypot" => Func::Hypot,
            "abs" | "absolute" | "fabs" => Func::Abs,
            "sqrt" => Func::Sqrt,
            "clip" => Func::Clip,
            "ones_like" => Func::OnesLike,
            "zeros_like" => Func::ZerosLike,
            "where" => Func::Where,
            _ => return None,
        };
        let allowed = match f {
            Func::OnesLike | Func::ZerosLike | Func::Where => numeric || awkward,
            Func::Abs => numeric || awkward || module.is_empty(),
            _ => numeric,
        };
        allowed.then_some(f)
    }

    /// How many arguments it takes.
    pub fn arity(self) -> usize {
        match self {
            Func::Hypot => 2,
            Func::Clip | Func::Where => 3,
            _ => 1,
        }
    }
}

/// Why an expression could not be parsed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message} (at character {position} of '{text}')")]
pub struct ParseError {
    /// What is wrong.
    pub message: String,
    /// Character offset in the expression.
    pub position: usize,
    /// The expression.
    pub text: String,
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Number(f64),
    Name(String),
    Op(&'static str),
    Open,
    Close,
    Comma,
}

impl fmt::Display for Token {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Token::Number(v) => write!(f, "{v}"),
            Token::Name(n) => write!(f, "{n}"),
            Token::Op(o) => write!(f, "{o}"),
            Token::Open => write!(f, "("),
            Token::Close => write!(f, ")"),
            Token::Comma => write!(f, ","),
        }
    }
}

const OPERATORS: [&str; 15] = [
    "**", "==", "!=", "<=", ">=", "<", ">", "+", "-", "*", "/", "&", "|", "~", "%",
];

fn tokenize(text: &str) -> Result<Vec<(Token, usize)>, ParseError> {
    let chars: Vec<char> = text.chars().collect();
    let fail = |message: String, position: usize| ParseError {
        message,
        position,
        text: text.to_string(),
    };
    let mut tokens = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let start = i;
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit()
            || (c == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit))
        {
            while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '.') {
                let exponent_sign = matches!(chars[i], 'e' | 'E')
                    && matches!(chars.get(i + 1), Some('+') | Some('-'));
                i += if exponent_sign { 2 } else { 1 };
            }
            let s: String = chars[start..i].iter().collect();
            let v = s
                .parse::<f64>()
                .map_err(|_| fail(format!("'{s}' is not a number"), start))?;
            tokens.push((Token::Number(v), start));
        } else if c.is_alphabetic() || c == '_' {
            while i < chars.len()
                && (chars[i].is_alphanumeric() || chars[i] == '_' || chars[i] == '.')
            {
                i += 1;
            }
            tokens.push((Token::Name(chars[start..i].iter().collect()), start));
        } else if c == '(' {
            tokens.push((Token::Open, start));
            i += 1;
        } else if c == ')' {
            tokens.push((Token::Close, start));
            i += 1;
        } else if c == ',' {
            tokens.push((Token::Comma, start));
            i += 1;
        } else {
            let rest: String = chars[i..chars.len().min(i + 2)].iter().collect();
            let op = OPERATORS
                .iter()
                .find(|op| rest.starts_with(*op))
                .ok_or_else(|| fail(format!("unexpected character '{c}'"), start))?;
            if *op == "%" {
                return Err(fail("the operator '%' is not supported".into(), start));
            }
            i += op.len();
            tokens.push((Token::Op(op), start));
        }
    }
    Ok(tokens)
}

/// Parses a `new_variables` expression.
pub fn parse(text: &str) -> Result<Expr, ParseError> {
    let tokens = tokenize(text)?;
    let mut p = Parser {
        tokens,
        pos: 0,
        text,
    };
    let e = p.comparison()?;
    match p.peek() {
        None => Ok(e),
        Some(t) => Err(p.fail(format!("unexpected '{t}'"))),
    }
}

struct Parser<'a> {
    tokens: Vec<(Token, usize)>,
    pos: usize,
    text: &'a str,
}

impl Parser<'_> {
    fn peek(&self) -> Option<&Token> {
        self.tokens.get(self.pos).map(|(t, _)| t)
    }

    fn fail(&self, message: String) -> ParseError {
        let position = self
            .tokens
            .get(self.pos)
            .map_or(self.text.chars().count(), |(_, p)| *p);
        ParseError {
            message,
            position,
            text: self.text.to_string(),
        }
    }

    /// Consumes the next token if it is the operator `op`.
    fn eat(&mut self, op: &str) -> bool {
        if matches!(self.peek(), Some(Token::Op(o)) if *o == op) {
            self.pos += 1;
            return true;
        }
        false
    }

    fn comparison(&mut self) -> Result<Expr, ParseError> {
        const CMP: [(&str, BinaryOp); 6] = [
            ("==", BinaryOp::Eq),
            ("!=", BinaryOp::Ne),
            ("<=", BinaryOp::Le),
            (">=", BinaryOp::Ge),
            ("<", BinaryOp::Lt),
            (">", BinaryOp::Gt),
        ];
        let left = self.or()?;
        let Some(&(_, op)) = CMP
            .iter()
            .find(|(s, _)| matches!(self.peek(), Some(Token::Op(o)) if o == s))
        else {
            return Ok(left);
        };
        self.pos += 1;
        let right = self.or()?;
        if CMP
            .iter()
            .any(|(s, _)| matches!(self.peek(), Some(Token::Op(o)) if o == s))
        {
            return Err(
                self.fail("chained comparisons are not supported; use parentheses and '&'".into())
            );
        }
        Ok(Expr::Binary(op, Box::new(left), Box::new(right)))
    }

    /// A left-associative level: `next (op next)*` for the operators `ops`.
    fn left_assoc(
        &mut self,
        ops: &[(&str, BinaryOp)],
        next: fn(&mut Self) -> Result<Expr, ParseError>,
    ) -> Result<Expr, ParseError> {
        let mut left = next(self)?;
        'outer: loop {
            for &(s, op) in ops {
                if self.eat(s) {
                    let right = next(self)?;
                    left = Expr::Binary(op, Box::new(left), Box::new(right));
                    continue 'outer;
                }
            }
            return Ok(left);
        }
    }

    fn or(&mut self) -> Result<Expr, ParseError> {
        self.left_assoc(&[("|", BinaryOp::Or)], Self::and)
    }

    fn and(&mut self) -> Result<Expr, ParseError> {
        self.left_assoc(&[("&", BinaryOp::And)], Self::sum)
    }

    fn sum(&mut self) -> Result<Expr, ParseError> {
        self.left_assoc(&[("+", BinaryOp::Add), ("-", BinaryOp::Sub)], Self::product)
    }

    fn product(&mut self) -> Result<Expr, ParseError> {
        self.left_assoc(&[("*", BinaryOp::Mul), ("/", BinaryOp::Div)], Self::unary)
    }

    fn unary(&mut self) -> Result<Expr, ParseError> {
        if self.eat("-") {
            return Ok(Expr::Unary(UnaryOp::Neg, Box::new(self.unary()?)));
        }
        if self.eat("+") {
            return self.unary();
        }
        if self.eat("~") {
            return Ok(Expr::Unary(UnaryOp::Not, Box::new(self.unary()?)));
        }
        self.power()
    }

    fn power(&mut self) -> Result<Expr, ParseError> {
        let base = self.atom()?;
        if self.eat("**") {
            // Right-associative, and binds tighter than a unary minus on its left only.
            let exponent = self.unary()?;
            return Ok(Expr::Binary(
                BinaryOp::Pow,
                Box::new(base),
                Box::new(exponent),
            ));
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Expr, ParseError> {
        let Some((token, _)) = self.tokens.get(self.pos).cloned() else {
            return Err(self.fail("the expression ends too early".into()));
        };
        self.pos += 1;
        match token {
            Token::Number(v) => Ok(Expr::Number(v)),
            Token::Open => {
                let e = self.comparison()?;
                self.expect_close()?;
                Ok(e)
            }
            Token::Name(name) if self.peek() == Some(&Token::Open) => {
                self.pos -= 1;
                let f = Func::from_name(&name)
                    .ok_or_else(|| self.fail(format!("the function '{name}' is not supported")))?;
                self.pos += 2;
                let mut args = Vec::new();
                if self.peek() != Some(&Token::Close) {
                    loop {
                        args.push(self.comparison()?);
                        if self.peek() != Some(&Token::Comma) {
                            break;
                        }
                        self.pos += 1;
                    }
                }
                self.expect_close()?;
                if args.len() != f.arity() {
                    return Err(self.fail(format!(
                        "'{name}' takes {} argument(s), {} given",
                        f.arity(),
                        args.len()
                    )));
                }
                Ok(Expr::Call(f, args))
            }
            Token::Name(name) if name.contains('.') => {
                self.pos -= 1;
                Err(self.fail(format!("'{name}' is not supported (attribute access)")))
            }
            Token::Name(name) => Ok(Expr::Var(name)),
            other => {
                self.pos -= 1;
                Err(self.fail(format!("unexpected '{other}'")))
            }
        }
    }

    fn expect_close(&mut self) -> Result<(), ParseError> {
        if self.peek() == Some(&Token::Close) {
            self.pos += 1;
            return Ok(());
        }
        Err(self.fail("expected ')'".into()))
    }
}

impl Expr {
    /// Every variable name it reads, in order of first appearance.
    pub fn variables(&self) -> Vec<&str> {
        let mut out = Vec::new();
        self.collect(&mut out);
        out
    }

    fn collect<'a>(&'a self, out: &mut Vec<&'a str>) {
        match self {
            Expr::Number(_) => {}
            Expr::Var(v) => {
                if !out.contains(&v.as_str()) {
                    out.push(v);
                }
            }
            Expr::Unary(_, e) => e.collect(out),
            Expr::Binary(_, a, b) => {
                a.collect(out);
                b.collect(out);
            }
            Expr::Call(_, args) => args.iter().for_each(|a| a.collect(out)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn var(n: &str) -> Box<Expr> {
        Box::new(Expr::Var(n.into()))
    }

    #[test]
    fn precedence_follows_python() {
        // `&` binds tighter than `|`, comparisons are loosest.
        let e = parse("(a == 1) | (b == 2) & ~c").unwrap();
        let Expr::Binary(BinaryOp::Or, _, right) = e else {
            panic!("{e:?}")
        };
        assert!(
            matches!(*right, Expr::Binary(BinaryOp::And, _, ref n) if matches!(**n, Expr::Unary(UnaryOp::Not, _)))
        );
        assert_eq!(
            parse("-a**2").unwrap(),
            Expr::Unary(
                UnaryOp::Neg,
                Box::new(Expr::Binary(
                    BinaryOp::Pow,
                    var("a"),
                    Box::new(Expr::Number(2.0))
                ))
            )
        );
        assert_eq!(
            parse("a - b - c").unwrap(),
            Expr::Binary(
                BinaryOp::Sub,
                Box::new(Expr::Binary(BinaryOp::Sub, var("a"), var("b"))),
                var("c")
            )
        );
        assert_eq!(
            parse("a / b * 1e-3").unwrap(),
            Expr::Binary(
                BinaryOp::Mul,
                Box::new(Expr::Binary(BinaryOp::Div, var("a"), var("b"))),
                Box::new(Expr::Number(1e-3))
            )
        );
    }

    #[test]
    fn functions_and_their_names() {
        let e = parse("np.log(np.hypot(part_px, part_py) / pfcand_sum_pt)").unwrap();
        assert_eq!(e.variables(), vec!["part_px", "part_py", "pfcand_sum_pt"]);
        assert!(matches!(
            parse("ak.ones_like(x)").unwrap(),
            Expr::Call(Func::OnesLike, _)
        ));
        assert!(matches!(
            parse("numpy.clip(x, 0, 1)").unwrap(),
            Expr::Call(Func::Clip, _)
        ));
        assert!(matches!(
            parse("ak.where(x > 1, 1, 0)").unwrap(),
            Expr::Call(Func::Where, _)
        ));
    }

    #[test]
    fn unsupported_input_is_an_error_that_says_what() {
        let msg = |s: &str| parse(s).unwrap_err().message;
        assert!(msg("np.argsort(x)").contains("'np.argsort' is not supported"));
        assert!(msg("ak.log(x)").contains("not supported"));
        assert!(msg("np.hypot(x)").contains("takes 2 argument(s), 1 given"));
        assert!(msg("x % 2").contains("'%'"));
        assert!(msg("a < b < c").contains("chained"));
        assert!(msg("(a + b").contains("expected ')'"));
        assert!(msg("a +").contains("ends too early"));
        assert!(msg("x.pt").contains("attribute"));
        assert!(msg("a $ b").contains("unexpected character '$'"));
    }
}
