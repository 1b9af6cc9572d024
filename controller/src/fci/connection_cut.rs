//! Cutting this process's TCP connections to the robot or the hand from another thread, the
//! deadline franka-rs's commands lack: its reply wait loops for ever while the peer's kernel
//! keeps the connection alive, and nothing of its API reaches the socket. Found by their peer
//! address among the process's open sockets and shut down (`shutdown(2)`, both directions): the
//! blocked `recv` returns at once, franka-rs reports the server closed the connection, and the
//! control thread's reconnect loop takes over. A Panda whose FCI connection closes ends the
//! session and its motion (and brakes on its communication reflex if it was commanded).

use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, ToSocketAddrs};

/// The robot's command port, where the configured address names none.
pub const ROBOT_PORT: u16 = 1337;
/// The hand's command port, where the configured address names none.
pub const GRIPPER_PORT: u16 = 1338;

/// The socket addresses `address` (`host` or `host:port`, as franka-rs takes it) resolves to,
/// with `default_port` where it names none. Empty when it does not resolve.
pub fn peers_of(address: &str, default_port: u16) -> Vec<SocketAddr> {
    let named = address
        .to_socket_addrs()
        .or_else(|_| (address, default_port).to_socket_addrs());
    named.map(Iterator::collect).unwrap_or_default()
}

/// Shuts down every TCP connection of this process whose peer is one of `peers`; returns how
/// many it shut down.
pub fn cut_connections_to(peers: &[SocketAddr]) -> usize {
    let Ok(fds) = std::fs::read_dir("/proc/self/fd") else {
        return 0;
    };
    let mut cut = 0;
    for entry in fds.flatten() {
        let Some(fd) = entry
            .file_name()
            .to_str()
            .and_then(|n| n.parse::<i32>().ok())
        else {
            continue;
        };
        if tcp_peer(fd).is_some_and(|p| peers.contains(&p)) {
            // SAFETY: shutdown(2) on a descriptor of this process takes no pointers; on a
            // descriptor closed meanwhile it fails with EBADF and changes nothing.
            if unsafe { libc::shutdown(fd, libc::SHUT_RDWR) } == 0 {
                cut += 1;
            }
        }
    }
    cut
}

/// The peer of `fd` if it is a connected TCP socket.
fn tcp_peer(fd: i32) -> Option<SocketAddr> {
    let mut kind: libc::c_int = 0;
    let mut len = core::mem::size_of::<libc::c_int>() as libc::socklen_t;
    // SAFETY: `kind` and `len` are valid for the writes getsockopt(2) makes; a descriptor that
    // is no socket fails with ENOTSOCK.
    let got = unsafe {
        libc::getsockopt(
            fd,
            libc::SOL_SOCKET,
            libc::SO_TYPE,
            (&mut kind as *mut libc::c_int).cast(),
            &mut len,
        )
    };
    if got != 0 || kind != libc::SOCK_STREAM {
        return None;
    }
    // SAFETY: an all-zero sockaddr_storage is a valid value of the plain C struct.
    let mut storage: libc::sockaddr_storage = unsafe { core::mem::zeroed() };
    let mut len = core::mem::size_of::<libc::sockaddr_storage>() as libc::socklen_t;
    // SAFETY: `storage` is large enough for any address getpeername(2) writes, and `len` says so.
    let got = unsafe {
        libc::getpeername(
            fd,
            (&mut storage as *mut libc::sockaddr_storage).cast(),
            &mut len,
        )
    };
    if got != 0 {
        return None;
    }
    match i32::from(storage.ss_family) {
        libc::AF_INET => {
            // SAFETY: the family says the storage holds a sockaddr_in.
            let a: libc::sockaddr_in =
                unsafe { *(&storage as *const _ as *const libc::sockaddr_in) };
            let ip = Ipv4Addr::from(u32::from_be(a.sin_addr.s_addr));
            Some(SocketAddr::new(IpAddr::V4(ip), u16::from_be(a.sin_port)))
        }
        libc::AF_INET6 => {
            // SAFETY: the family says the storage holds a sockaddr_in6.
            let a: libc::sockaddr_in6 =
                unsafe { *(&storage as *const _ as *const libc::sockaddr_in6) };
            let ip = Ipv6Addr::from(a.sin6_addr.s6_addr);
            Some(SocketAddr::new(IpAddr::V6(ip), u16::from_be(a.sin6_port)))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;
    use std::net::{TcpListener, TcpStream};

    #[test]
    fn a_read_blocked_on_a_peer_that_never_answers_returns_once_its_connection_is_cut() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let peer = listener.local_addr().unwrap();
        let mut client = TcpStream::connect(peer).unwrap();
        // The peer accepts and never answers (its kernel keeps the connection alive).
        let (_server, _) = listener.accept().unwrap();
        let reader = std::thread::spawn(move || client.read(&mut [0u8; 16]));
        std::thread::sleep(std::time::Duration::from_millis(50));
        assert!(!reader.is_finished(), "blocked until cut");
        // Another peer's connections are left alone.
        let other = TcpListener::bind("127.0.0.1:0").unwrap();
        let _kept = TcpStream::connect(other.local_addr().unwrap()).unwrap();
        assert_eq!(cut_connections_to(&[peer]), 1);
        assert_eq!(reader.join().unwrap().unwrap(), 0, "end of stream at once");
        assert_eq!(cut_connections_to(&[other.local_addr().unwrap()]), 1);
    }

    #[test]
    fn an_address_with_or_without_its_port_resolves() {
        let with = peers_of("127.0.0.1:4242", ROBOT_PORT);
        assert_eq!(with, ["127.0.0.1:4242".parse().unwrap()]);
        let without = peers_of("127.0.0.1", GRIPPER_PORT);
        assert_eq!(without, ["127.0.0.1:1338".parse().unwrap()]);
        assert!(peers_of("no such host.invalid", ROBOT_PORT).is_empty());
    }
}
