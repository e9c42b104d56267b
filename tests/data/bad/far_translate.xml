<scene version="3.0.0">
    <shape type="rectangle">
        <transform name="to_world"><translate x="1e30"/></transform>
    </shape>
</scene>
