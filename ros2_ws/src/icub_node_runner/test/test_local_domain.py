from icub_node_runner.local_domain import clear_port_files, DOMAIN_GAIN, PORT_BASE, port_files


def test_only_the_domains_own_port_files_are_cleared(tmp_path):
    first = PORT_BASE + DOMAIN_GAIN * 71                     # 25150
    own = [f'fastrtps_port{first}', f'fastrtps_port{first}_el', f'fastrtps_port{first}_sl',
           f'sem.fastrtps_port{first}_mutex', f'fastrtps_port{first + DOMAIN_GAIN - 1}']
    others = [f'fastrtps_port{first - 1}', f'fastrtps_port{first + DOMAIN_GAIN}',
              'fastrtps_1832e821c3bf8e0b', 'fastrtps_1832e821c3bf8e0b_el', 'unrelated']
    for name in own + others:
        (tmp_path / name).write_bytes(b'')
    assert sorted(p.name for p in port_files(71, tmp_path)) == sorted(own)
    assert clear_port_files(71, tmp_path) == len(own)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(others)
    assert clear_port_files(71, tmp_path) == 0
