${real} ${P}step(${P}state *s, ${real} voltage_v,
    ${real} ${BASE})
