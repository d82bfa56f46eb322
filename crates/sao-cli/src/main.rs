fn main() {
    eprintln!("sao: the command line is not built yet");
    std::process::exit(2);
}
